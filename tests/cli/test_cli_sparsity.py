"""`codesign sparsity`: sizes, nonzeros, blocks by name, structural rank, spy plots."""

from __future__ import annotations

import json

from codesign_ocp import examples
from codesign_ocp.cli import main
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.report.sparsity import SparsityReport, nlp_counts

PNG = b"\x89PNG"


def test_brachistochrone_report_names_blocks_and_full_rank(problem_file, workdir, capsys):
    f = problem_file("brachistochrone", N=8)
    assert main(["sparsity", str(f)]) == 0
    out = workdir / "runs" / "brachistochrone-sparsity"
    d = json.loads((out / "sparsity.json").read_text())
    assert d["blocks"]["variables"] == ["final_time.slide", "states.slide", "interior.slide",
                                        "controls.slide"]
    assert d["blocks"]["constraints"] == ["defects.slide"]
    jac_blocks = {b["block"] for b in d["blocks"]["jacobian"]}
    assert "states.slide × defects.slide" in jac_blocks
    assert "final_time.slide × defects.slide" in jac_blocks
    st = d["structure"]
    assert st["full_row_rank"] and st["structural_rank"] == d["sizes"]["n_constraints"]
    assert st["n_dependent_rows"] == st["n_empty_rows"] == st["n_unused_variables"] == 0
    j = d["jacobian"]
    assert 0 < j["density"] < 1 and j["nnz"] == d["sizes"]["nnz_jacobian"]
    assert d["hessian"]["nnz_lower"] == d["sizes"]["nnz_hessian"]
    md = (out / "sparsity.md").read_text()
    assert "full row rank" in md and "states.slide × defects.slide" in md
    for png in ("jacobian.png", "hessian.png"):
        assert (out / png).read_bytes()[:4] == PNG
    assert "full row rank" in capsys.readouterr().out


def test_design_block_is_named(problem_file, workdir):
    f = problem_file("actuator_sizing", N=6)
    assert main(["sparsity", str(f), "--out", "sp"]) == 0
    d = json.loads((workdir / "sp" / "sparsity.json").read_text())
    blocks = {b["block"]: b for b in d["blocks"]["jacobian"]}
    assert blocks["design.plant × defects.move"]["n_cols"] == 1
    assert "design.plant × controls.move" in {b["block"] for b in d["blocks"]["hessian"]}


def test_structural_defects_are_named():
    p = examples.brachistochrone(N=4)
    p.boundary_constraint("start_again", p.initial("x"), lb=0, ub=0)  # x(0) is fixed already
    p.boundary_constraint("v_end", p.final("v"), lb=3, ub=3)
    p.boundary_constraint("v_end_again", 2 * p.final("v"), lb=6, ub=6)
    p.design("idle", lb=0, ub=1)  # in no equation
    d = SparsityReport.from_nlp(TranscribedNLP(p, "radau", 3)).to_dict()
    st = d["structure"]
    assert not st["full_row_rank"]
    empty = [r["name"] for r in st["empty_rows"]]
    assert empty == ["boundary constraint start_again in scenario slide"]
    dependent = {r["name"] for r in st["dependent_rows"]}
    assert "boundary constraint start_again in scenario slide" in dependent
    assert ("boundary constraint v_end in scenario slide" in dependent
            or "boundary constraint v_end_again in scenario slide" in dependent)
    assert [v["name"] for v in st["unused_variables"]] == ["design variable idle (plant)"]
    assert st["dependent_rows"][0]["type"] == "equality"


def test_inequalities_do_not_count_against_the_rank():
    p = examples.bryson_denham(N=5)
    p.path_constraint("x1_again", p.variables["x1"].sym, ub=1 / 9)  # more rows than unknowns
    d = SparsityReport.from_nlp(TranscribedNLP(p, "radau", 3)).to_dict()
    assert d["sizes"]["n_constraints"] > d["sizes"]["n_free_variables"]
    assert d["structure"]["full_row_rank"]
    assert d["structure"]["n_rows"] == d["sizes"]["n_equality"]


def test_counts_match_the_report():
    nlp = TranscribedNLP(examples.cart_pole(N=5), "hermite_simpson")
    rep = SparsityReport.from_nlp(nlp)
    assert nlp_counts(nlp) == rep.counts
    assert rep.counts["n_variables"] == nlp.w.numel()
