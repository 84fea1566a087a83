"""The benchmark arm built three times: twolink, Pinocchio and MuJoCo.

All three describe the same two rods: revolute joints about world z, the arm
moving in the x-y plane, gravity along -y, each link's mass at ``lc`` along
the link with rotational inertia ``I`` about its centre of mass. The
benchmark checks that the three give the same forward dynamics before it
times anything.
"""

from __future__ import annotations

import numpy as np

from twolink import Arm


def pinocchio_model(arm: Arm):
    """A ``pinocchio.Model`` (and its Data) of ``arm``; None if Pinocchio is not installed."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -arm.g, 0.0, 0.0, 0.0, 0.0]))
    base = pin.SE3.Identity()
    base.translation = np.array([arm.base[0], arm.base[1], 0.0])
    j1 = model.addJoint(0, pin.JointModelRZ(), base, "shoulder")
    # Rod along the body x axis: only the inertia about z matters for the
    # planar motion; the other two axes get the same value so the tensor is
    # a valid one.
    model.appendBodyToJoint(j1, pin.Inertia(arm.m1, np.array([arm.lc1, 0.0, 0.0]), np.eye(3) * arm.I1),
                            pin.SE3.Identity())
    elbow = pin.SE3.Identity()
    elbow.translation = np.array([arm.l1, 0.0, 0.0])
    j2 = model.addJoint(j1, pin.JointModelRZ(), elbow, "elbow")
    model.appendBodyToJoint(j2, pin.Inertia(arm.m2, np.array([arm.lc2, 0.0, 0.0]), np.eye(3) * arm.I2),
                            pin.SE3.Identity())
    return model, model.createData()


def mujoco_xml(arm: Arm, dt: float = 1e-3, integrator: str = "RK4") -> str:
    """MJCF text of ``arm``: two hinges about z, explicit inertials, no contacts."""
    # MuJoCo rejects a zero inertia; the rods' own axis gets a tiny one that
    # cannot matter (rotation about it is impossible with z hinges).
    i1 = max(arm.I1, 1e-12)
    i2 = max(arm.I2, 1e-12)
    bx, by = arm.base
    return f"""
<mujoco model="twolink">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt!r}" integrator="{integrator}" gravity="0 {-arm.g!r} 0">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>
    <body name="link1" pos="{bx!r} {by!r} 0">
      <joint name="shoulder" type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <inertial pos="{arm.lc1!r} 0 0" mass="{arm.m1!r}" diaginertia="{i1!r} {i1!r} {i1!r}"/>
      <body name="link2" pos="{arm.l1!r} 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" damping="0" armature="0"/>
        <inertial pos="{arm.lc2!r} 0 0" mass="{arm.m2!r}" diaginertia="{i2!r} {i2!r} {i2!r}"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="shoulder" gear="1"/>
    <motor joint="elbow" gear="1"/>
  </actuator>
</mujoco>
"""


def mujoco_model(arm: Arm, dt: float = 1e-3, integrator: str = "RK4"):
    """A ``mujoco.MjModel`` (and its MjData) of ``arm``; None if MuJoCo is not installed."""
    try:
        import mujoco
    except ImportError:
        return None
    model = mujoco.MjModel.from_xml_string(mujoco_xml(arm, dt, integrator))
    return model, mujoco.MjData(model)
