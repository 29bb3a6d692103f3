"""TorchRL envs: the batched multi-body env, the morphology transform and the action delay."""

from torchrl_abs.envs.batched import DELTA_KEY, MultiBodyEnv
from torchrl_abs.envs.transforms import ActionDelay, MorphologyTransform, copy_model_into
from torchrl_abs.envs.worlds import BatchWorlds, ThreadWorlds, make_worlds
from torchrl_abs.robots import get_task
from torchrl_abs.robots.tasks import GYMNASIUM_TASKS, DMCWalkerTask, LocomotionTask, Task, gymnasium_task

__all__ = [
    "DELTA_KEY",
    "GYMNASIUM_TASKS",
    "ActionDelay",
    "BatchWorlds",
    "DMCWalkerTask",
    "LocomotionTask",
    "MorphologyTransform",
    "MultiBodyEnv",
    "Task",
    "ThreadWorlds",
    "copy_model_into",
    "get_task",
    "gymnasium_task",
    "make_worlds",
]
