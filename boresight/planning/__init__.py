"""Planning before a test (and what a recorded session's own targets are worth), in one direction of imports:
the grid of a layout (``layout``) and the observations of a planned layout, its error sizes put in (``model``:
what :mod:`boresight.estimate.predict` propagates); the pod's cameras
read from a session (``cameras``); the pod's layout and prediction (``pod``); one camera's tables, sweeps and
the checked inputs (``single``); a recorded session (``recorded``); the Monte Carlo / posterior checks of the
sweeps (``checks``). Parsing the command line and the text are the CLI's (:mod:`boresight.cli.plan_inputs`,
:mod:`boresight.cli.plan_text`)."""
