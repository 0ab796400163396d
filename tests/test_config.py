"""Settings: presets that ship with the package, by name beside file paths; both configs validate on
construction and serialise alike."""

import json

import pytest

from steerable.config import TrainConfig, load_config, read_settings_file, settings_path, shipped_settings
from steerable.errors import InputError
from steerable.methods.maps.config import MapsConfig, maps_config_from_dict


def test_the_presets_ship_inside_the_package():
    presets = shipped_settings()
    assert {"places", "keydoor-rnd-only"} <= set(presets)
    assert all("steerable" in path.parts and path.is_file() for path in presets.values())
    assert set(shipped_settings("sweeps")) == {"four-rooms-subgoal"}  # its held-out scenario file is no spec


def test_a_preset_is_read_by_name_and_a_file_by_its_path(tmp_path):
    places = load_config("places")
    assert places.explore_memory and places.stop_when_explored and places.editing == "none"
    assert load_config("keydoor-rnd-only", task="keydoor").count_bonus == 0.0
    own = tmp_path / "mine.json"
    own.write_text(json.dumps({"episodes": 7}))
    assert load_config(own).episodes == 7


def test_a_file_of_a_presets_name_wins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "places").write_text(json.dumps({"episodes": 3}))
    assert settings_path("places") == (tmp_path / "places").relative_to(tmp_path)
    assert read_settings_file("places") == {"episodes": 3}


def test_an_unknown_name_lists_what_ships_and_a_missing_path_is_named(tmp_path):
    with pytest.raises(InputError, match=r"plaices: no such file, nor a preset \(shipped: .*places"):
        load_config("plaices")
    with pytest.raises(InputError, match="no such config file"):
        load_config(tmp_path / "absent.json")
    with pytest.raises(InputError, match="nor a shipped sweep"):
        settings_path("four-rooms", "sweeps")


def test_both_configs_validate_on_construction_and_serialise_by_to_dict():
    with pytest.raises(InputError, match="stop_when_explored needs explore_memory"):
        TrainConfig(stop_when_explored=True)
    with pytest.raises(InputError, match="moves are 4 or 8"):
        MapsConfig(moves=6)
    assert TrainConfig(**TrainConfig().to_dict()) == TrainConfig()
    assert maps_config_from_dict(MapsConfig(moves=8, loss="td").to_dict()) == MapsConfig(moves=8, loss="td")
    for config in (TrainConfig(), MapsConfig()):
        assert config.validate() is config
        assert json.loads(json.dumps(config.to_dict())) == config.to_dict()  # a run's config.json holds it
