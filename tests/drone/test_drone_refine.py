"""Mesh refinement of the drone co-design (issue 14): the estimate finds the winch's threshold
crossing, and the refined design validates no worse than the design on the uniform mesh
(slow: two co-design NLPs and four validation flights, ~6 min on 2 cores under load)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))


@pytest.mark.slow
def test_refinement_near_the_threshold_crossing_does_not_worsen_the_validated_cost(tmp_path):
    import drone_refine

    out = tmp_path / "refine.json"
    assert (
        drone_refine.main(["--file", "ground_short", "--max-rounds", "2", "--out", str(out)]) == 0
    )
    r = json.loads(out.read_text())
    before, after = r["codesign"], r["refined"]
    assert before["status"] == after["status"] == "Solve_Succeeded"
    # the largest estimated errors lie at the spring's threshold crossing (within 15 intervals)
    crossings = np.array(before["threshold_crossings_t"])
    assert crossings.size >= 1
    assert min(before["errors"]["worst_distance_to_crossing_h"][:10]) <= 1.0
    assert max(before["errors"]["worst_distance_to_crossing_h"][:10]) <= 15.0
    # refinement split intervals there: more intervals, a smaller worst error
    assert after["intervals"] > before["intervals"]
    assert after["errors"]["max_error"] < before["errors"]["max_error"]
    # and the validated cost on both flights is not worse (1e-4 relative)
    for flight in ("codesign", "long"):
        assert after["validated"][flight]["cost"] <= before["validated"][flight]["cost"] * (
            1 + 1e-4
        )
