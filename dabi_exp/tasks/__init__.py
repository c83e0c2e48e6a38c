"""Tasks: the seam (:mod:`dabi_exp.tasks.seam`: what a task is, its env's interface) and the
tasks we ship, one package each (``put_in_drawer/``). A task is chosen by ``task=<name>``
(``conf/task/<name>.yaml``)."""

from dabi_exp.tasks.seam import Task, TaskEnv, TaskObject, default_task, load_task

__all__ = ["Task", "TaskEnv", "TaskObject", "default_task", "load_task"]
