"""Estimation: acquisition windows, target identification, alignment (q-method + outlier test), the error model and
the uncertainty (analytic, Monte Carlo, posterior), the results and result.json. Modules import geometry,
formats and image, never reports or cli."""
