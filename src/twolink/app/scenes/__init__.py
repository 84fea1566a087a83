"""One scene per task of the mini-project: state and input handling, no drawing.

Each scene module registers its class (:func:`.registry.register`); the
imports below give the order of the tabs and of the keys 1, 2, 3, ... A new
scene is a new module here plus its import line.
"""

from __future__ import annotations

from .base import Frame, LabContext, Scene
from .registry import SCENE_CLASSES, register

# The order of these imports is the order of the tabs and of the keys 1, 2, 3, ...
# isort: off
from .follow import FollowScene
from .wall import WallScene
from .spring import SpringScene
from .workspace import WorkspaceScene
from .swingup import SwingUpScene
# isort: on

__all__ = ["Frame", "LabContext", "Scene", "SCENE_CLASSES", "register",
           "FollowScene", "WallScene", "SpringScene", "WorkspaceScene", "SwingUpScene"]
