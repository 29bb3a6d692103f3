"""TorchRL envs: the batched multi-body env and the morphology transform."""

from torchrl_abs.envs.batched import DELTA_KEY, MultiBodyEnv
from torchrl_abs.envs.tasks import AntTask, DMCWalkerTask, HumanoidTask, Task, Walker2dTask, get_task
from torchrl_abs.envs.transforms import MorphologyTransform, copy_model_into
from torchrl_abs.envs.worlds import BatchWorlds, ThreadWorlds, make_worlds

__all__ = [
    "DELTA_KEY",
    "AntTask",
    "BatchWorlds",
    "DMCWalkerTask",
    "HumanoidTask",
    "MorphologyTransform",
    "MultiBodyEnv",
    "Task",
    "ThreadWorlds",
    "Walker2dTask",
    "copy_model_into",
    "get_task",
    "make_worlds",
]
