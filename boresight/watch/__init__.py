"""``boresight watch``: guide the acquisition while it happens (README "On the test day").

Modules: :mod:`~boresight.watch.growing` (files read as they grow), :mod:`~boresight.watch.folder` (the
windows and the Session of the ready ones, rebuilt from the folder), :mod:`~boresight.watch.solve` (the
adapter to the solve, with its caches), :mod:`~boresight.watch.predict` (the adapter to the planner: the
next placements), :mod:`~boresight.watch.verdicts` (the adapter to the verdicts),
:mod:`~boresight.watch.status` (status.json), :mod:`~boresight.watch.page` (index.html),
:mod:`~boresight.watch.run` (the loop and its exit codes).
"""

__all__: list[str] = []
