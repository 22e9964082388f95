"""Every count the session report states comes from the tables it draws (issue 32): the use sentence ("seen
by" and "used" per camera) against the summary table and result.json, the rejections caption against its
table, the long tables' "N acquisitions" against their rows, the rejected candidates' count against theirs; on
the demo (paper preset, seed 16), the faults and the cluttered sessions, built without the notebook."""

from __future__ import annotations

import re

import pytest
from test_report import Page

from boresight.estimate.pipeline import solve_session
from boresight.estimate.serialise import result_dict
from boresight.reports import session_report as sr

SESSIONS = {"demo": ("paper", 16), "faults": ("faults", 1), "cluttered": ("cluttered", 0)}


@pytest.fixture(scope="module", params=list(SESSIONS))
def solved(request, simulated):
    preset, seed = SESSIONS[request.param]
    folder, _ = simulated(preset=preset, seed=seed)
    sol = solve_session(folder)
    return request.param, sol, result_dict(sol)


def _page(html):
    page = Page()
    page.feed(html)
    return page


def _number(text, pattern):
    m = re.search(pattern, text)
    assert m, (pattern, text)
    return int(m.group(1))


@pytest.mark.slow
def test_stated_counts_equal_the_tables_and_result_json(solved, tmp_path):
    name, sol, res = solved
    words = " ".join(re.sub("<[^>]+>", " ", sr.rejected_list_html(sol)).split())
    n_acq, n_bad = len(res["acquisitions"]), sum(not a["used"] for a in res["acquisitions"])
    assert words.startswith(f"{n_acq} acquisitions, {n_acq - n_bad} used"), words
    assert ("rejected (for every camera)" in words) == (n_bad > 0)
    summary = {r["camera"]: r for r in _page(sr.summary_html(sol)).tables["summary"] if "camera" in r}
    for c in res["cameras"]:
        seen = _number(words, rf"{c['id']} in (\d+) \(")
        used = _number(words, rf"{c['id']} in \d+ \((\d+) used")
        assert seen == len(c["points"]) and used == c["n_used"] == sum(p["used"] for p in c["points"])
        assert used == int(summary[c["id"]]["n_used"]) and seen - used == int(summary[c["id"]]["n_rejected"])
        if seen - used:
            assert _number(words, rf"{c['id']} in \d+ \(\d+ used, (\d+) rejected") == seen - used
    assert ("have no image of that camera" in words) == any(len(c["points"]) < n_acq for c in res["cameras"])
    assert "Every acquisition and every point was used" not in words
    # the rejections caption against its own table (or the note when it is empty)
    rej_html = sr.rejections_html(sol, tmp_path)
    rej_rows = [r for r in _page(rej_html).tables.get("rejections", []) if "camera" in r]
    caption = " ".join(re.sub("<[^>]+>", " ", rej_html).split())
    n_acq_rejected = _number(caption, r"(\d+) of \d+ acquisitions? rejected")
    assert n_acq_rejected == n_bad == sum(r["camera"] == "all" for r in rej_rows)
    n_pts = _number(caption, r"(\d+) points? rejected in total")
    assert n_pts == sum(r["camera"] != "all" for r in rej_rows) == sum(len(c["points"]) - c["n_used"]
                                                                        for c in res["cameras"])
    # the acquisitions table: the noun's count is its rows'
    acq_html = sr.acquisitions_html(sol, tmp_path)
    acq_rows = [r for r in _page(acq_html).tables["acquisitions"] if "acquisition" in r]
    assert len(acq_rows) == n_acq
    if 'id="acquisitions-summary"' in acq_html:
        assert _number(acq_html, r'id="acquisitions-summary">(\d+) acquisitions:') == n_acq
        counts = {r["reason"]: int(r["count"]) for r in _page(acq_html).tables["acquisitions-counts"] if "count" in r}
        assert counts.get("used", 0) == n_acq - n_bad and sum(counts.values()) == n_acq
    # the rejected candidates: the head's count is the table's rows
    cand_html = sr.rejected_candidates_html(sol, tmp_path)
    if "rejected-candidates-head" in cand_html:
        rows = [r for r in _page(cand_html).tables["rejected-candidates"] if "camera" in r]
        assert _number(cand_html, r"</b>: (\d+) candidates? in") == len(rows)
    assert name in SESSIONS


def test_use_sentence_by_hand():
    # three acquisitions, T02 rejected (AHRS); pan saw all three (T03's point rejected), ir only T01 and T02
    from types import SimpleNamespace

    import pandas as pd

    acq = pd.DataFrame({"id": ["T01", "T02", "T03"], "used": [True, False, True],
                        "reason": [None, "AHRS moving", None]})
    pan = pd.DataFrame({"acquisition": ["T01", "T02", "T03"], "used": [True, False, False],
                        "reason": [None, "AHRS moving", "off the prediction"]})
    ir = pd.DataFrame({"acquisition": ["T01", "T02"], "used": [True, False], "reason": [None, "AHRS moving"]})
    sol = SimpleNamespace(acquisitions=acq, cameras={"pan": SimpleNamespace(id="pan", points=pan),
                                                     "ir": SimpleNamespace(id="ir", points=ir)})
    assert sr.use_counts(sol) == {"acquisitions": 3, "acquisitions_used": 2, "acquisitions_rejected": 1,
                                  "cameras": {"pan": {"seen": 3, "used": 1, "rejected": 2},
                                              "ir": {"seen": 2, "used": 1, "rejected": 1}}}
    html = sr.rejected_list_html(sol)
    assert ("3 acquisitions, 2 used, 1 rejected (for every camera). Target seen by pan in 3 (1 used, 2 rejected), "
            "ir in 2 (1 used, 1 rejected); the other acquisitions have no image of that camera (the target outside "
            "its view).") in html
    assert "acquisition <b>T02</b> (every camera)" in html and "point <b>T03</b> of pan" in html
    acq["used"] = True
    pan["used"], ir["used"] = True, True
    html = sr.rejected_list_html(sol)
    assert "3 acquisitions, 3 used. Target seen by pan in 3 (3 used), ir in 2 (2 used)" in html
    assert "Nothing was rejected." in html and "<ul" not in html
