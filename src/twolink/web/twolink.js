// twolink in the browser: the public API of the port (ES modules, no dependencies).
export { Arm, wrapAngle, nearestBranch } from './model.js';
export { Wall, Env, contactForce } from './env.js';
export { rk4, contactSubsteps } from './integrator.js';
export { Quintic, quintic } from './trajectory.js';
export { Controller, ComputedTorque, PDGravity, Impedance, WallPush, KinematicFollower, goalFromTarget } from './controllers.js';
export { Simulator, simulate } from './simulate.js';
export { FixedClock } from './clock.js';
export { JointLimits, boundaryCurves, reachableInLimits } from './workspace.js';
export { LQR } from './lqr.js';
export { EnergySwingUp, SWINGUP_SYSTEMS, Q_UP } from './swingup.js';
export { care } from './riccati.js';
export { SWINGUP, BENCHMARK } from './constants.js';
