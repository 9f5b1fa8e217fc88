"""A dm_control-style task suite on the water: boats, buoys, a submarine and a swimmer in waves.

```python
from mjfloat import suite

env = suite.load("boat", "station_keeping", task_kwargs={"random": 0, "hs": (0.3, 0.8)})
timestep = env.reset()
...
env.close()  # detaches the Hydro of the environment's model
```

Every environment is a ``dm_control.rl.control.Environment`` (``mjfloat.suite.base.Environment``) on a
``dm_control.mujoco.Physics`` with its own MjModel and its own attached ``mjfloat.Hydro``, so several
environments may live in one process. The sea state comes from ``task_kwargs`` (``base.SEA_KEYS``: ``hs``,
``wind_speed``, ``wind_direction``, ``calm``, ``random_sea``, ...) and is drawn per episode from the task's
random state.
"""

from __future__ import annotations

import collections

from mjfloat.suite import boat, buoy, submarine, swimmer
from mjfloat.suite.base import HYDRO_KEYS, SEA_KEYS  # noqa: F401  (re-exported)

_DOMAINS = collections.OrderedDict(
  (module.__name__.rsplit(".", 1)[-1], module) for module in (boat, buoy, submarine, swimmer))


def _get_tasks(tag):
  result = []
  for domain_name, domain in _DOMAINS.items():
    tasks = domain.SUITE if tag is None else domain.SUITE.tagged(tag)
    result.extend((domain_name, task_name) for task_name in tasks.keys())
  return tuple(result)


ALL_TASKS = _get_tasks(None)
"""Every (domain name, task name) pair."""
BENCHMARKING = _get_tasks("benchmarking")
TASKS_BY_DOMAIN = {d: tuple(t for dd, t in ALL_TASKS if dd == d) for d in _DOMAINS}


def load(domain_name, task_name, task_kwargs=None, environment_kwargs=None, visualize_reward=False):
  """An environment of the suite, as ``dm_control.suite.load``.

  Args:
    domain_name: one of ``TASKS_BY_DOMAIN``.
    task_name: a task of that domain.
    task_kwargs: keywords of the task: ``random``, ``time_limit``, the sea state (``SEA_KEYS``),
      ``points``/``hydro_seed`` (``HYDRO_KEYS``) and the task's own.
    environment_kwargs: keywords of the ``control.Environment`` (``control_timestep``, ``flat_observation``,
      ``time_limit``, ...).
    visualize_reward: colour the bodies by the reward in rendered frames.

  Raises:
    ValueError: for an unknown domain, task or keyword, naming the valid choices.
  """
  if domain_name not in _DOMAINS:
    raise ValueError(f"unknown domain {domain_name!r}; valid domains: {sorted(_DOMAINS)}")
  domain = _DOMAINS[domain_name]
  if task_name not in domain.SUITE:
    raise ValueError(f"unknown task {task_name!r} in domain {domain_name!r}; valid tasks: {sorted(domain.SUITE)}")
  task_kwargs = dict(task_kwargs or {})
  if environment_kwargs is not None:
    task_kwargs["environment_kwargs"] = environment_kwargs
  env = domain.SUITE[task_name](**task_kwargs)
  env.task.visualize_reward = visualize_reward
  return env


__all__ = ["ALL_TASKS", "BENCHMARKING", "HYDRO_KEYS", "SEA_KEYS", "TASKS_BY_DOMAIN", "load"]
