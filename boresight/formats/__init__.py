"""File formats: the session folder v1 and its per-file readers (TOML, CSV, RTKLIB .pos, intrinsics YAML, images),
file output. Formats import geometry, never estimate."""
