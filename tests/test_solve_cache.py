"""The solve's cache seam (``solve_session(..., cache=SolveCache)``): a second solve of the same folder
through the cache reads and decodes no image and recomputes no window or uncertainty (counted through the
stores and through the image bytes the identification reads), and every result equals the uncached solve's;
a window's key follows its own samples, not the samples after it."""

from __future__ import annotations

import ast
import json
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

import boresight
from boresight.estimate.cache import SolveCache, window_keys
from boresight.estimate.pipeline import solve_session
from boresight.estimate.serialise import result_dict
from boresight.formats.session import load_session
from boresight.simulate import simulate_session


class Store(dict):
    """A dict that counts its look-ups (found / not found) and its writes."""

    def __init__(self):
        super().__init__()
        self.hits = self.misses = self.writes = 0

    def get(self, key, default=None):
        if key in self:
            self.hits += 1
        else:
            self.misses += 1
        return super().get(key, default)

    def __setitem__(self, key, value):
        self.writes += 1
        super().__setitem__(key, value)


class Bytes(dict):
    """``Session.image_bytes`` counting the images the identification reads (each read is then decoded)."""

    reads = 0

    def pop(self, key, default=None):       # the identification takes each image's bytes once
        self.reads += 1
        return super().pop(key, default)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache") / "s"
    simulate_session(folder, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    return load_session(folder)


def _counted(session):
    return replace(session, image_bytes=Bytes(session.image_bytes))


def _json(result) -> str:
    return json.dumps(result_dict(result), sort_keys=True)


def test_second_solve_decodes_nothing_and_equals_the_uncached_solve(session):
    n_images = int((session.acquisitions["ir"].astype(str) != "").sum())
    n_windows = len(session.acquisitions)
    assert n_images >= 3
    plain = _counted(session)
    reference = _json(solve_session(plain))
    assert plain.image_bytes.reads == n_images        # the uncached solve reads every image once

    cache = SolveCache(Store(), Store(), Store())
    first = _counted(session)
    assert _json(solve_session(first, cache=cache)) == reference
    assert first.image_bytes.reads == n_images
    assert (cache.candidates.writes, cache.windows.writes, cache.uncertainty.writes) == (n_images, n_windows, 1)

    second = _counted(session)
    assert _json(solve_session(second, cache=cache)) == reference
    assert second.image_bytes.reads == 0               # no image read, so none decoded
    assert (cache.candidates.writes, cache.windows.writes, cache.uncertainty.writes) == (n_images, n_windows, 1)
    assert (cache.candidates.hits, cache.windows.hits, cache.uncertainty.hits) == (n_images, n_windows, 1)


def test_a_store_left_out_is_not_cached(session):
    cache = SolveCache(candidates=Store())
    assert _json(solve_session(session, cache=cache)) == _json(solve_session(session, cache=SolveCache()))
    again = _counted(session)
    solve_session(again, cache=cache)
    assert again.image_bytes.reads == 0 and cache.candidates.hits == len(cache.candidates)


def test_window_key_follows_the_window_content_only(session):
    a = next(session.acquisitions.itertuples(index=False))
    key = window_keys(session)[0]
    ahrs = session.ahrs
    inside = ahrs.index[(ahrs["time"] >= a.start) & (ahrs["time"] <= a.end)]
    after = ahrs.index[ahrs["time"] > a.end]
    assert len(inside) and len(after)
    moved = ahrs.copy()
    moved.loc[inside[len(inside) // 2], "pitch_deg"] += 0.01
    assert window_keys(replace(session, ahrs=moved))[0] != key
    grown = ahrs.copy()
    grown.loc[after, "pitch_deg"] += 5.0                                  # later samples: not this window's
    grown = pd.concat([grown, grown.tail(1).assign(time=grown["time"].iloc[-1] + pd.Timedelta(1, "s"))],
                      ignore_index=True)
    assert window_keys(replace(session, ahrs=grown))[0] == key
    turned = replace(session.declination, deg=session.declination.deg + 1.0)
    assert window_keys(replace(session, declination=turned))[0] != key


#: the one module attribute the package assigns on purpose: the standard library's documented hook for how
#: warnings are shown (the CLI prints them as one "boresight CMD: warning: ..." line)
ALLOWED = {("__init__.py", "warnings.showwarning")}


def _assigned_attributes(tree):
    for node in ast.walk(tree):
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else [])
        while targets:
            t = targets.pop()
            if isinstance(t, (ast.Tuple, ast.List)):
                targets.extend(t.elts)
            elif isinstance(t, ast.Attribute):
                root = t.value
                while isinstance(root, ast.Attribute):
                    root = root.value
                if isinstance(root, ast.Name):
                    yield root.id, t


def test_no_module_attribute_is_assigned_in_the_package():
    """The seam is explicit: no module of the package assigns an attribute of a module it imported
    (``pipeline.acquisition_table = ...``, ``identify._Identifier.candidates_pass = ...``)."""
    bad = []
    for path in Path(boresight.__file__).parent.rglob("*.py"):
        tree = ast.parse(path.read_text())
        modules = {a.asname or a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                   for a in n.names}
        modules |= {a.asname or a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names
                    if a.name[:1].islower() and n.level}
        for name, t in _assigned_attributes(tree):
            if name in modules and (path.name, ast.unparse(t)) not in ALLOWED:
                bad.append(f"{path.relative_to(path.parents[1])}:{t.lineno}: {ast.unparse(t)}")
    assert not bad, "module attributes assigned:\n" + "\n".join(bad)
