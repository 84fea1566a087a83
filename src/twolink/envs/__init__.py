"""Gymnasium environments of the two-link arm (the optional extra ``twolink[gym]``).

Importing this package registers, with Gymnasium,

``twolink/Reach-v0``
    move the tip to a random target (:class:`ReachEnv`, :class:`ReachVectorEnv`);
``twolink/Push-v0``
    press the tip on a random wall with a set normal force (:class:`PushEnv`,
    :class:`PushVectorEnv`);
``twolink/AcrobotSwingUp-v0``, ``twolink/PendubotSwingUp-v0``
    the RealAIGym swing-up and balance of the underactuated arm, torque on the
    active joint only, the benchmark's criteria at the end of an episode
    (:class:`AcrobotSwingUpEnv`, :class:`PendubotSwingUpEnv` and their vector
    environments).

Use them as ``gymnasium.make("twolink/Reach-v0")`` after ``import twolink.envs``,
or as ``gymnasium.make("twolink.envs:twolink/Reach-v0")``, which imports the
package itself (Gymnasium 1.x no longer loads environments from package entry
points). ``gymnasium.make_vec(id, num_envs=B)`` gives the native vector
environment, which steps all ``B`` environments in one compiled call.
See docs/gym.md.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError:  # pragma: no cover - the extra is not installed
    raise ImportError("twolink.envs needs Gymnasium: pip install 'twolink[gym]'") from None

from .push import PushEnv, PushVectorEnv
from .reach import ReachEnv, ReachVectorEnv
from .swingup import AcrobotSwingUpEnv, AcrobotSwingUpVectorEnv, PendubotSwingUpEnv, PendubotSwingUpVectorEnv
from .tasks import DEFAULT_ARM, PushTask, ReachTask, SwingUpTask

__all__ = ["ReachEnv", "ReachVectorEnv", "PushEnv", "PushVectorEnv", "AcrobotSwingUpEnv", "AcrobotSwingUpVectorEnv",
           "PendubotSwingUpEnv", "PendubotSwingUpVectorEnv", "ReachTask", "PushTask", "SwingUpTask", "DEFAULT_ARM",
           "ENV_IDS"]

ENV_IDS = ("twolink/Reach-v0", "twolink/Push-v0", "twolink/AcrobotSwingUp-v0", "twolink/PendubotSwingUp-v0")

# (The swing-up environments end their own episodes after the protocol's 10 s, whatever their control
# period: no TimeLimit.)
for _id, _module, _single, _vector, _steps in (
        ("twolink/Reach-v0", "reach", "ReachEnv", "ReachVectorEnv", 50),
        ("twolink/Push-v0", "push", "PushEnv", "PushVectorEnv", 100),
        ("twolink/AcrobotSwingUp-v0", "swingup", "AcrobotSwingUpEnv", "AcrobotSwingUpVectorEnv", None),
        ("twolink/PendubotSwingUp-v0", "swingup", "PendubotSwingUpEnv", "PendubotSwingUpVectorEnv", None)):
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=f"twolink.envs.{_module}:{_single}",
                           vector_entry_point=f"twolink.envs.{_module}:{_vector}", max_episode_steps=_steps)
