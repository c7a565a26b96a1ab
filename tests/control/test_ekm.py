"""The ekm reacher plugin: its settings are EkmSettings, defaults and all."""

from __future__ import annotations

from dataclasses import fields

from hybridnav.control.ekm import EKMReacher, EkmSettings
from hybridnav.plugins import plugin_parameters, reachers


def test_the_plugins_parameters_are_the_settings_fields_with_their_defaults() -> None:
    params = plugin_parameters(EKMReacher)
    assert params.pop("init_seed") == 0
    assert params == {f.name: f.default for f in fields(EkmSettings)}


def test_the_registry_builds_the_settings_from_the_config_keys() -> None:
    reacher = reachers.create({"name": "ekm", "gamma_d": 321.0, "mapping": "direct"})
    assert isinstance(reacher, EKMReacher)
    assert reacher.model.settings == EkmSettings(gamma_d=321.0, mapping="direct")
    assert reacher.model.updates == 0
