"""Decoders: numpy inference against scikit-learn's own, model-file validation, fine-tuning,
and the packaged baseline's integrity."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handctl.p2gi import MLP, ModelFileError, baseline_dir, load_baseline, schemas_for
from handctl.p2gi.finetune import fine_tune
from handctl.p2gi.mlp import weights_sha256
from handctl.p2gi.training import fit_posture_decoder, fit_shape_estimator

PS, SS = schemas_for()
RNG = np.random.default_rng(0)


def _posture_data(n: int = 300, shift: float | np.ndarray = 0.0, seed: int = 0) -> tuple[np.ndarray, list[str]]:
    x = np.random.default_rng(seed).normal(size=(n, PS.size))
    y = np.array(["power", "precision", "lateral"])[np.argmax(x[:, :3] + shift, axis=1)]
    return x, y.tolist()


@pytest.fixture(scope="module")
def posture() -> MLP:
    x, y = _posture_data()
    return fit_posture_decoder(x, y, PS, seed=0, max_iter=8)


def test_numpy_inference_matches_scikit_learn(posture: MLP) -> None:
    pytest.importorskip("sklearn")
    import sklearn.neural_network as nn

    x, y = _posture_data()
    ref = nn.MLPClassifier(hidden_layer_sizes=posture.meta.hidden_layers, max_iter=8, random_state=0,
                           batch_size=256, tol=1e-6, n_iter_no_change=8, alpha=1e-4)
    mean, scale = np.asarray(posture.meta.x_mean), np.asarray(posture.meta.x_scale)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref.fit((x - mean) / scale, y)
    order = [list(ref.classes_).index(c) for c in posture.meta.classes]
    np.testing.assert_allclose(posture.predict_proba(x), ref.predict_proba((x - mean) / scale)[:, order], atol=1e-10)


def test_shape_regressor_round_trips_through_its_files(tmp_path: Path) -> None:
    x = RNG.normal(size=(200, SS.size))
    y = np.column_stack([20 + 5 * x[:, 0], x[:, 1], x[:, 2], x[:, 3]])
    model = fit_shape_estimator(x, y, SS, seed=1, max_iter=5)
    model.save(tmp_path / "shape")
    back = MLP.load(tmp_path / "shape.npz", SS)
    np.testing.assert_array_equal(back.predict(x), model.predict(x))
    assert back.meta.weights_sha256 == weights_sha256(model.weights, model.biases)
    assert not any(Path(tmp_path).glob("*.pkl"))


def test_truncated_archive_is_a_clear_error(posture: MLP, tmp_path: Path) -> None:
    npz, _ = posture.save(tmp_path / "posture")
    npz.write_bytes(npz.read_bytes()[:200])
    with pytest.raises(ModelFileError, match="truncated"):
        MLP.load(tmp_path / "posture")


def test_wrong_schema_is_refused(posture: MLP, tmp_path: Path) -> None:
    posture.save(tmp_path / "posture")
    with pytest.raises(ModelFileError, match="retrain"):
        MLP.load(tmp_path / "posture", SS)
    meta = json.loads((tmp_path / "posture.json").read_text())
    meta["schema_name"] = "something-else"
    (tmp_path / "posture.json").write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match="schema_name"):
        MLP.load(tmp_path / "posture")


def test_nan_weights_are_refused(posture: MLP, tmp_path: Path) -> None:
    posture.save(tmp_path / "posture")
    with np.load(tmp_path / "posture.npz") as z:
        arrays = {k: z[k].copy() for k in z.files}
    arrays["W2"][0, 0] = np.nan
    np.savez(tmp_path / "posture.npz", **arrays)
    with pytest.raises(ModelFileError, match="NaN"):
        MLP.load(tmp_path / "posture")


def test_changed_weights_fail_the_hash(posture: MLP, tmp_path: Path) -> None:
    posture.save(tmp_path / "posture")
    with np.load(tmp_path / "posture.npz") as z:
        arrays = {k: z[k].copy() for k in z.files}
    arrays["b0"][0] += 1e-3
    np.savez(tmp_path / "posture.npz", **arrays)
    with pytest.raises(ModelFileError, match="hash"):
        MLP.load(tmp_path / "posture")


def test_fine_tuning_adapts_to_a_new_users_data(posture: MLP) -> None:
    x, y = _posture_data(200, shift=np.array([1.5, 0.0, 0.0]), seed=7)  # this user's data lean to one class
    before = np.mean(np.array(posture.meta.classes)[posture.predict_proba(x).argmax(1)] == np.array(y))
    tuned = fine_tune(posture, x, y, seed=3, epochs=4)
    after = np.mean(np.array(tuned.meta.classes)[tuned.predict_proba(x).argmax(1)] == np.array(y))
    assert after > before
    again = fine_tune(posture, x, y, seed=3, epochs=4)
    assert weights_sha256(again.weights, again.biases) == weights_sha256(tuned.weights, tuned.biases)


def test_packaged_baseline_loads_and_is_small() -> None:
    dec = load_baseline()
    assert dec.posture is not None and dec.shape is not None
    assert len(dec.posture.meta.hidden_layers) == 5 and len(dec.shape.meta.hidden_layers) == 5
    assert sum(p.stat().st_size for p in baseline_dir().glob("*.npz")) < 1_000_000
