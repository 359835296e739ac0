"""`vio ablate` writes the table, the JSON and the plot, one scored row per variant; as the one-sequence `vio batch`,
it keeps the variants already run."""

import json

from mdvio.vio.cli import main


def test_ablate_two_variants(synthetic_dynamic_3s, tmp_path, capsys):
    out = tmp_path / "ablation"
    argv = [
        "ablate",
        "--sequence",
        str(synthetic_dynamic_3s),
        "--out",
        str(out),
        "--classifier",
        "oracle",
        "--variants",
        "orb-looks,freak-off",
        "--no-progress",
    ]
    assert main(argv) == 0
    rows = json.loads((out / "ablation.json").read_text())["rows"]
    assert [r["variant"] for r in rows] == ["orb, appearance only", "freak, filter off"]
    for row in rows:
        assert row["status"] == "ok" and row["eval_error"] is None
        assert row["ate_rmse_m"] < 0.15 and row["poses"] > 0  # 3 s with the oracle: a few times what either row gives
    assert rows[0]["corners_dropped"]["moving"] > 0 and sum(rows[1]["corners_dropped"].values()) == 0
    table = (out / "ablation.md").read_text()
    assert table.count("| orb, appearance only |") == 1 and "| freak, filter off |" in capsys.readouterr().out
    assert (out / "ablation.png").read_bytes()[:4] == b"\x89PNG"
    # the one-sequence case of `vio batch`: run again, the variants already there are kept, not rerun
    written = {p: p.stat().st_mtime_ns for p in out.glob("*/report.json")}
    assert len(written) == 2 and main(argv) == 0
    assert json.loads((out / "ablation.json").read_text())["rows"] == rows
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/report.json")} == written


def test_unknown_variant_is_a_user_error(synthetic_dynamic_3s, tmp_path, capsys):
    argv = ["ablate", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path), "--variants", "sift-on"]
    assert main(argv) == 2
    assert "variant 'sift-on'" in capsys.readouterr().err
