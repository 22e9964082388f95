"""Estimation: acquisition windows, target identification, alignment (q-method + outlier test), the error model and
the uncertainty (analytic, Monte Carlo, posterior), the prediction of what a layout gives (``predict``), the
results and result.json. Modules import geometry, formats and image, never planning, watch, reports or cli."""
