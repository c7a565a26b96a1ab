"""The ekm reacher plugin."""

from __future__ import annotations


def test_ekm_reacher_takes_every_setting_with_its_default() -> None:
    """The plugin's keyword list mirrors EkmSettings: same names, same defaults."""
    import inspect
    from dataclasses import fields

    from hybridnav.control.ekm import EKMReacher, EkmSettings

    signature = inspect.signature(EKMReacher.__init__).parameters
    for f in fields(EkmSettings):
        assert signature[f.name].default == f.default, f.name
    reacher = EKMReacher(gamma_d=321.0, mapping="direct")
    assert reacher.model.settings == EkmSettings(gamma_d=321.0, mapping="direct")
