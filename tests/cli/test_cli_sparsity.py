"""`codesign sparsity` on real problem files: sizes, nonzeros, blocks by name, structural rank,
spy plots."""

from __future__ import annotations

import json

from cli_helpers import (
    ACTUATOR,
    BRACHISTOCHRONE,
    BRYSON_DENHAM,
    CART_POLE,
    check_sizes,
    grid,
    summary,
    variant,
)

from codesign_ocp.cli import main

PNG = b"\x89PNG"


def report(folder) -> dict:
    return json.loads((folder / "sparsity.json").read_text())


def test_brachistochrone_report_names_blocks_and_full_rank(workdir, capsys):
    assert main(["sparsity", BRACHISTOCHRONE, *grid(8)]) == 0
    out = workdir / "runs" / "brachistochrone-sparsity"
    d = report(out)
    assert d["blocks"]["variables"] == [
        "final_time.slide",
        "states.slide",
        "interior.slide",
        "controls.slide",
    ]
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
    assert "N: 8" in (out / "config.resolved.yaml").read_text()
    assert "full row rank" in capsys.readouterr().out


def test_design_block_is_named(workdir):
    assert main(["sparsity", ACTUATOR, *grid(6), "--out", "sp"]) == 0
    blocks = {b["block"]: b for b in report(workdir / "sp")["blocks"]["jacobian"]}
    assert blocks["design.plant × defects.move"]["n_cols"] == 1
    hessian = {b["block"] for b in report(workdir / "sp")["blocks"]["hessian"]}
    assert "design.plant × controls.move" in hessian


def test_structural_defects_are_named(workdir, capsys):
    f = variant(
        BRACHISTOCHRONE,
        workdir,
        "defective",
        constraints={
            "boundary": [
                {
                    "name": "start_again",
                    "expr": "initial(x)",
                    "lb": 0,
                    "ub": 0,
                },  # x(0) is fixed already
                {"name": "v_end", "expr": "final(v)", "lb": 3, "ub": 3},
                {"name": "v_end_again", "expr": "2*final(v)", "lb": 6, "ub": 6},
            ]
        },
        design={"idle": {"lb": 0, "ub": 1}},
    )  # in no equation
    assert main(["sparsity", str(f), *grid(4)]) == 0
    st = report(workdir / "runs" / "defective-sparsity")["structure"]
    assert not st["full_row_rank"]
    empty = [r["name"] for r in st["empty_rows"]]
    assert empty == ["boundary constraint start_again in scenario slide"]
    dependent = {r["name"] for r in st["dependent_rows"]}
    assert "boundary constraint start_again in scenario slide" in dependent
    assert (
        "boundary constraint v_end in scenario slide" in dependent
        or "boundary constraint v_end_again in scenario slide" in dependent
    )
    assert [v["name"] for v in st["unused_variables"]] == ["design variable idle (plant)"]
    assert st["dependent_rows"][0]["type"] == "equality"
    out = capsys.readouterr().out
    assert f"RANK DEFICIENT: {st['n_dependent_rows']} dependent rows" in out
    assert "1 rows without a free variable" in out and "1 free variables are used nowhere" in out


def test_inequalities_do_not_count_against_the_rank(workdir):
    f = variant(
        BRYSON_DENHAM,
        workdir,
        "bound_twice",
        constraints={
            "path": [
                {"name": "x1_bound", "expr": "x1 - l", "ub": 0},
                {"name": "x1_again", "expr": "x1", "ub": "1/9"},
                {"name": "x1_thrice", "expr": "2*x1", "ub": "2/9"},  # more rows than unknowns
            ]
        },
    )
    assert main(["sparsity", str(f), *grid(5)]) == 0
    d = report(workdir / "runs" / "bound_twice-sparsity")
    assert d["sizes"]["n_constraints"] > d["sizes"]["n_free_variables"]
    assert d["structure"]["full_row_rank"]
    assert d["structure"]["n_rows"] == d["sizes"]["n_equality"]


def test_counts_agree_across_commands(workdir, capsys):
    """check, sparsity and solve count the same NLP (IPOPT's counts for the Hessian)."""
    args = [CART_POLE, *grid(5), "--set", "transcription.scheme=hermite_simpson"]
    assert main(["check", *args]) == 0
    checked = check_sizes(capsys.readouterr().out)
    assert main(["sparsity", *args]) == 0
    sizes = report(workdir / "runs" / "cart_pole-sparsity")["sizes"]
    assert checked == {k: sizes[k] for k in checked}
    assert main(["solve", *args, "--quiet"]) == 0
    assert summary(workdir / "runs" / "cart_pole")["nlp"] == checked


def test_spy_plots_show_the_dense_design_and_final_time_columns():
    """One design column and one final-time column beside 27 000 others were a pixel wide or
    less, under the frame: drawn wide, they fill the height of the picture."""
    import numpy as np
    from matplotlib.colors import to_rgb

    from codesign_ocp import examples
    from codesign_ocp.nlp import TranscribedNLP
    from codesign_ocp.report import plots
    from codesign_ocp.report.sparsity import SparsityReport

    p = examples.actuator_sizing(N=3000)
    sc = p.scenarios[0]
    sc.free_tf, sc.tf_bounds = True, (0.5, 2.0)
    rep = SparsityReport.from_nlp(TranscribedNLP(p, "radau", 3))
    fig = plots.spy_figure(rep.jacobian, rep.constraints.blocks, rep.variables.blocks, "J")
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3] / 255.0
    ax = fig.axes[0]
    height = rgb.shape[0]
    m = rep.jacobian.shape[0]
    for column in (0, 1):  # the design variable b, the final time
        x, y_top = ax.transData.transform((column + 0.5, 0.0))
        _, y_bottom = ax.transData.transform((column + 0.5, m))
        strip = rgb[int(height - y_top) + 2 : int(height - y_bottom) - 2, int(round(x))]
        wide = np.all(np.abs(strip - to_rgb(plots.WIDE)) < 0.15, axis=1)
        assert wide.mean() > 0.9, (column, wide.mean())
