"""Variant keys: `<descriptor>-<judge>` sets the descriptor and how motion is judged."""

from __future__ import annotations

import pytest

from mdvio.errors import InputError
from mdvio.vio.config import PipelineConfig
from mdvio.vio.studies.ablation import default_variants
from mdvio.vio.studies.variants import parse_variant, variant_config


@pytest.mark.parametrize(
    ("key", "filter_on", "evidence", "classifier"),
    [
        ("mdnet-on", True, False, "mdnet"),  # as configured: by default looks alone
        ("mdnet-off", False, False, "mdnet"),
        ("orb-looks", True, False, "mdnet"),
        ("mdnet-geometry", True, True, "none"),
        ("mdnet-both", True, True, "mdnet"),
        ("freak-oracle", True, False, "motion-oracle"),
    ],
)
def test_a_key_sets_the_filter_the_belief_and_the_classifier(key, filter_on, evidence, classifier) -> None:
    config = variant_config(PipelineConfig(), parse_variant(key))
    assert config.frontend.verification.descriptor == key.split("-")[0]
    assert (config.frontend.filter.motion_filter, config.frontend.filter.motion_evidence) == (filter_on, evidence)
    assert config.frontend.classification.classifier == classifier


def test_unknown_keys_are_one_line_errors() -> None:
    for key in ("mdnet", "mdnet-maybe", "sift-on"):
        with pytest.raises(InputError, match="expected <descriptor>-<on|off|looks"):
            parse_variant(key)


def test_the_true_motion_row_needs_the_motion_truth(tmp_path) -> None:
    (tmp_path / "mav0" / "cam0").mkdir(parents=True)
    assert "mdnet-oracle" not in [v.key for v in default_variants(tmp_path)]
    (tmp_path / "mav0" / "cam0" / "moving_now").mkdir()
    keys = [v.key for v in default_variants(tmp_path)]
    assert keys[:5] == ["mdnet-off", "mdnet-looks", "mdnet-geometry", "mdnet-both", "mdnet-oracle"]
