"""One scene per task of the mini-project: state and input handling, no drawing."""

from __future__ import annotations

from .base import Frame, LabContext, Scene
from .follow import FollowScene
from .spring import SpringScene
from .wall import WallScene
from .workspace import WorkspaceScene

SCENE_CLASSES = {
    "follow": FollowScene,
    "wall": WallScene,
    "spring": SpringScene,
    "workspace": WorkspaceScene,
}

__all__ = ["Frame", "LabContext", "Scene", "SCENE_CLASSES",
           "FollowScene", "WallScene", "SpringScene", "WorkspaceScene"]
