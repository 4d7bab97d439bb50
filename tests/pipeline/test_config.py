"""awh.toml: typos and wrong types are caught with the key named; the warehouse keeps its config."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from pipeline.config import Config, config_from_dict, load_config, to_toml
from pipeline.errors import ConfigError
from pipeline.workspace import init_warehouse


def _error(text: str) -> str:
    with pytest.raises(ConfigError) as caught:
        config_from_dict(tomllib.loads(text), "awh.toml")
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_defaults_are_the_papers() -> None:
    config = Config()
    assert config.qsr.qdc_boundaries_m == [0.25, 0.5, 1.0]
    assert config.qsr.qdc_labels == ["touch", "near", "medium", "ignore"]
    assert config.qsr.filter_window == 10
    assert (config.codewords.max_path_nodes, config.codewords.max_rows) == (4, 2)
    assert config.models.low_pass_min_docs == 5
    assert (config.models.alpha, config.models.beta) == (0.5, 0.03)
    assert (config.vb.seed_alpha, config.vb.seed_beta, config.vb.batch_size) == (0.005, 0.01, 5)
    assert config.models.classification_threshold == 0.3
    assert config.observations.gap_split_s == 2.0


def test_unknown_key_names_the_closest_valid_key() -> None:
    message = _error("[qsr]\nfilter_windw = 5\n")
    assert "'qsr.filter_windw'" in message and "'qsr.filter_window'" in message
    message = _error("[codeword]\nmax_rows = 3\n")
    assert "'codeword'" in message and "'codewords'" in message
    assert "'qsr.filter_window'" in _error("filter_window = 3\n")


def test_wrong_type_names_key_and_expected_type() -> None:
    message = _error('[qsr]\nfilter_window = "ten"\n')
    assert "qsr.filter_window must be an integer" in message and "'ten'" in message
    assert "a list of numbers" in _error('[qsr]\nqdc_boundaries_m = ["a"]\n')
    assert "true or false" not in _error("[models]\nalpha = true\n")
    assert "models.alpha must be a number" in _error("[models]\nalpha = true\n")
    assert "must be a table" in _error("qsr = 3\n")


def test_bad_values_are_explained() -> None:
    assert "increasing" in _error("[qsr]\nqdc_boundaries_m = [0.5, 0.25]\n")
    assert "one more label" in _error('[qsr]\nqdc_labels = ["a", "b"]\n')
    assert "not a joint" in _error('[qsr]\ntpcc_origin = "nose"\n')
    assert "IANA" in _error('[warehouse]\ntime_zone = "Mars/Olympus"\n')
    assert "manual or learned" in _error('[objects]\nsource = "guessed"\n')
    assert "use float64 or float32" in _error('[vb]\ne_step_dtype = "float16"\n')


def test_integers_are_accepted_for_numbers() -> None:
    config = config_from_dict(tomllib.loads("[observations]\ngap_split_s = 3\n"))
    assert config.observations.gap_split_s == 3.0
    assert isinstance(config.observations.gap_split_s, float)


def test_toml_round_trip_of_every_parameter() -> None:
    config = config_from_dict(tomllib.loads(
        '[qsr]\nqtc_quantisation_m = 0.1\n[ingest]\ntopic_roles = { "/people/skeleton" = '
        '"skeleton" }\n'))
    assert config_from_dict(tomllib.loads(to_toml(config))) == config


def test_load_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[qsr\n")
    with pytest.raises(ConfigError, match="invalid TOML") as caught:
        load_config(bad)
    assert str(bad) in str(caught.value)


def test_warehouse_stores_its_configuration(tmp_path: Path) -> None:
    config = config_from_dict(tomllib.loads("[qsr]\nfilter_window = 5\n"))
    result = init_warehouse(tmp_path / "wh", config)
    assert result.created
    assert load_config(result.warehouse.config_path) == config
    again = init_warehouse(tmp_path / "wh", config)
    assert not again.created
    with pytest.raises(ConfigError, match=r"qsr\.filter_window 5 -> 10"):
        init_warehouse(tmp_path / "wh", Config())
