"""Reports: figures (computing nothing), HTML helpers, the notebook runner, the session and planning reports and
the batch index."""
