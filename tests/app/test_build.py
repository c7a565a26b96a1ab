"""From a config to objects: a trained model is loaded at this edge, and nowhere deeper."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hybridnav.app.build import build_reacher
from hybridnav.control.ekm import EKMReacher
from hybridnav.errors import HybridNavError
from hybridnav.io.ekm_file import read_model


def test_a_model_runs_the_trial_asked_for(compose_cfg, ci_model: Path) -> None:
    reacher = build_reacher(compose_cfg("run", "reacher=ekm", f"model={ci_model}", "model_trial=0"))
    assert isinstance(reacher, EKMReacher)
    stored = read_model(ci_model).models[0]
    np.testing.assert_array_equal(reacher.model.control_matrices, stored.control_matrices)
    # its own settings, but the reversing range navigation drives any map with
    assert reacher.model.settings == replace(stored.settings, mirror_max_distance_m=0.1)
    with pytest.raises(HybridNavError, match=r"^model_trial: .* has trials 0\.\.0, got 3"):
        build_reacher(compose_cfg("run", "reacher=ekm", f"model={ci_model}", "model_trial=3"))


def test_a_bad_model_file_is_one_line_naming_it(compose_cfg, tmp_path: Path) -> None:
    path = tmp_path / "ekm.h5"
    path.write_text("not a model\n")
    with pytest.raises(HybridNavError, match=r"ekm\.h5: not a readable HDF5 file"):
        build_reacher(compose_cfg("run", "reacher=ekm", f"model={path}"))


def test_a_reacher_that_takes_no_map_refuses_a_model(compose_cfg, ci_model: Path) -> None:
    with pytest.raises(HybridNavError, match=r"^model: reacher=classic runs no trained map"):
        build_reacher(compose_cfg("run", "reacher=classic", f"model={ci_model}"))


def test_a_run_records_the_settings_its_model_ran_with(compose_cfg, ci_model: Path) -> None:
    """The reacher node the record keeps is the model's, not the ekm.yaml it overrode."""
    import yaml

    from hybridnav.app.build import as_run
    from hybridnav.app.config import resolved_yaml

    cfg = compose_cfg("run", "reacher=ekm", f"model={ci_model}")
    recorded = yaml.safe_load(resolved_yaml(as_run(cfg)))
    stored = read_model(ci_model)
    assert recorded["reacher"] == {
        "name": "ekm",
        **stored.settings.as_dict(),
        "mirror_max_distance_m": 0.1,
    }
    assert recorded["reacher"]["anneal_steps"] == 16000  # CI_TRAINING's, not ekm.yaml's 80000
    assert (recorded["model"], recorded["model_trial"]) == (str(ci_model), 0)
    plain = compose_cfg("run", "reacher=classic")
    assert as_run(plain) is plain


def test_a_navigation_run_drives_a_trained_map_with_its_own_reversing_range(
    compose_cfg, ci_model: Path
) -> None:
    """mirror_max_distance_m shapes only how a map is driven: the §3.1 training leaves it
    unlimited (train.yaml), a navigation run takes its reacher config's (ekm.yaml), and the
    run's record says which it ran with."""
    import yaml

    from hybridnav.app.build import as_run
    from hybridnav.app.config import resolved_yaml

    assert read_model(ci_model).settings.mirror_max_distance_m is None
    cfg = compose_cfg("run", "reacher=ekm", f"model={ci_model}")
    assert build_reacher(cfg).model.settings.mirror_max_distance_m == 0.1
    assert yaml.safe_load(resolved_yaml(as_run(cfg)))["reacher"]["mirror_max_distance_m"] == 0.1
    cfg = compose_cfg(
        "run", "reacher=ekm", f"model={ci_model}", "reacher.mirror_max_distance_m=null"
    )
    assert build_reacher(cfg).model.settings.mirror_max_distance_m is None
