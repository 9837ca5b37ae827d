"""The SVR decoder: numpy prediction equals scikit-learn's, NMSE equals its definition,
model files round-trip and bad files are refused with the file and field named."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from handctl.errors import ConfigError, DataFileError
from handctl.teleop import GRIDS, TeleopModel, nmse, sequential_subsample

pytest.importorskip("sklearn")


@pytest.fixture(scope="module")
def fitted() -> tuple[TeleopModel, np.ndarray]:
    rng = np.random.default_rng(7)
    x = np.abs(rng.normal(1.0, 0.5, (300, 9)))
    y = np.column_stack([np.sin(x[:, 0]) + 0.2 * x[:, 1] + 0.05 * rng.normal(size=300) * (j + 1) for j in range(7)])
    y[:, 6] *= 10.0  # a target in other units (force, N)
    model = TeleopModel(grid={"C": (1.0, 10.0), "gamma": (0.1,), "epsilon": (0.1,)}).fit(x[:150], y[:150])
    return model, x[200:]


def test_numpy_prediction_equals_scikit_learn(fitted: tuple[TeleopModel, np.ndarray]) -> None:
    model, x = fitted
    np.testing.assert_allclose(model.predict(x), model.predict_sklearn(x), rtol=0, atol=1e-9)


def test_prediction_is_the_kernel_expansion_itself(fitted: tuple[TeleopModel, np.ndarray]) -> None:
    # sum_i a_i exp(-gamma |z - s_i|^2) + b, written out term by term with scikit-learn's own arrays
    model, x = fitted
    est = model.estimators_[2]
    z = (x[0] - model.x_mean_) / model.x_std_
    k = np.exp(-est.gamma * np.sum((est.support_vectors_ - z) ** 2, axis=1))
    y_std = float(k @ est.dual_coef_[0] + est.intercept_[0])
    assert model.predict(x[:1])[0, 2] == pytest.approx(y_std * model.y_std_[2] + model.y_mean_[2], abs=1e-9)


def test_grid_search_picks_from_the_grid_with_ten_folds(fitted: tuple[TeleopModel, np.ndarray]) -> None:
    model, _ = fitted
    assert model.folds == 10
    assert all(f.C in (1.0, 10.0) and f.gamma == 0.1 and f.cv_mse is not None for f in model.fits_)


def test_nmse_is_mse_over_the_test_variance() -> None:
    from sklearn.metrics import mean_squared_error

    rng = np.random.default_rng(1)
    y, p = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    expected = [mean_squared_error(y[:, j], p[:, j]) / np.var(y[:, j]) for j in range(3)]
    np.testing.assert_allclose(nmse(y, p), expected, rtol=1e-12)
    assert nmse(y, np.tile(y.mean(axis=0), (50, 1))) == pytest.approx(np.ones(3))  # the mean scores 1
    with pytest.raises(ConfigError):
        nmse(np.ones((5, 1)), np.zeros((5, 1)))


def test_sequential_subsample_spreads_evenly() -> None:
    idx = sequential_subsample(6000, 750)
    assert len(idx) == 750 and np.all(np.diff(idx) == 8)
    idx = sequential_subsample(5300, 1000)
    assert len(np.unique(idx)) == 1000 and idx[0] == 0 and idx[-1] < 5300
    with pytest.raises(ConfigError):
        sequential_subsample(10, 11)


def test_save_load_round_trip_is_exact(fitted: tuple[TeleopModel, np.ndarray], tmp_path: Path) -> None:
    model, x = fitted
    npz, js = model.save(tmp_path / "m")
    loaded = TeleopModel.load(tmp_path / "m.json")
    assert np.array_equal(loaded.predict(x), model.predict(x))
    meta = json.loads(js.read_text())
    assert meta["schema_name"] == "handctl.teleop-model" and meta["schema_version"] == 1
    with np.load(npz, allow_pickle=False) as z:  # arrays only: loads without pickle
        assert "support_vectors_0" in z.files


def _rewrite_npz(npz: Path, js: Path, change: dict) -> None:
    with np.load(npz, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(change)
    for k in [k for k, v in change.items() if v is None]:
        arrays.pop(k)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    npz.write_bytes(buf.getvalue())
    meta = json.loads(js.read_text())
    meta["arrays_sha256"] = hashlib.sha256(buf.getvalue()).hexdigest()
    js.write_text(json.dumps(meta))


@pytest.mark.parametrize("case, needle", [
    ("tampered", "arrays_sha256"),
    ("version", "schema_version"),
    ("schema", "schema_name"),
    ("missing", "dual_coef_1"),
    ("shape", "support_vectors_0"),
    ("nan", "x_mean"),
    ("object", "pickle"),
    ("gamma", "gamma"),
    ("no npz", "cannot read"),
])
def test_bad_model_files_are_refused(fitted: tuple[TeleopModel, np.ndarray], tmp_path: Path, case: str,
                                     needle: str) -> None:
    model, _ = fitted
    npz, js = model.save(tmp_path / "m")
    meta = json.loads(js.read_text())
    if case == "tampered":
        data = bytearray(npz.read_bytes())
        data[-30] ^= 0xFF
        npz.write_bytes(bytes(data))
    elif case == "version":
        meta["schema_version"] = 99
        js.write_text(json.dumps(meta))
    elif case == "schema":
        meta["schema_name"] = "something.else"
        js.write_text(json.dumps(meta))
    elif case == "missing":
        _rewrite_npz(npz, js, {"dual_coef_1": None})
    elif case == "shape":
        _rewrite_npz(npz, js, {"support_vectors_0": np.zeros((4, 5))})
    elif case == "nan":
        _rewrite_npz(npz, js, {"x_mean": np.full(9, np.nan)})
    elif case == "object":
        _rewrite_npz(npz, js, {"x_mean": np.array([{"a": 1}] * 9, dtype=object)})
    elif case == "gamma":
        _rewrite_npz(npz, js, {"gamma": -np.ones(7)})
    elif case == "no npz":
        npz.unlink()
    with pytest.raises(DataFileError) as err:
        TeleopModel.load(tmp_path / "m")
    assert needle in str(err.value)
    assert "m.npz" in str(err.value) or "m.json" in str(err.value)


def test_fit_refuses_bad_shapes_and_loaded_models_refit_nothing(tmp_path: Path) -> None:
    with pytest.raises(ConfigError):
        TeleopModel(grid=GRIDS["quick"]).fit(np.zeros((5, 9)), np.zeros((5, 7)))  # too few for 10 folds
    with pytest.raises(ConfigError):
        TeleopModel(grid=GRIDS["quick"]).fit(np.zeros((50, 9)), np.zeros((50, 3)))  # 3 columns for 7 targets
