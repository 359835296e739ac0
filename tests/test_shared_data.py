"""The shared data folder is found beside the checkout, whichever module asks (training configs, tests, benches)."""

from __future__ import annotations

from pathlib import Path

from mdvio.shared_data import SHARED_DATA_ENV, shared_data, shared_data_root
from mdvio.training.config import get_config

CHECKOUT = Path(__file__).resolve().parents[1]


def test_default_is_beside_the_checkout(monkeypatch):
    monkeypatch.delenv(SHARED_DATA_ENV, raising=False)
    assert shared_data_root() == CHECKOUT.parent / "shared" / "data"
    # the training configurations read the real folders from there (a config once looked one folder higher)
    assert get_config("quick-street").extra_data == (str(CHECKOUT.parent / "shared" / "data" / "camvid"),)


def test_the_environment_overrides_it(monkeypatch, tmp_path):
    monkeypatch.setenv(SHARED_DATA_ENV, str(tmp_path))
    assert shared_data("camvid", "val") == str(tmp_path / "camvid" / "val")
    assert get_config("street").heldout_data == (str(tmp_path / "camvid"),)
