"""The P2GI decoders at run time: multilayer perceptrons evaluated in plain numpy.

A model is two files side by side: ``<stem>.npz`` with the weights (``W0, b0, ... W5,
b5``: five hidden layers then the output layer) and ``<stem>.json`` with everything else
(:class:`ModelMeta`: the feature schema, the input scaler, the classes or output names and
their scaler, the training seed, hashes of the training data and of the weights). No
pickle: ``numpy.load(..., allow_pickle=False)`` reads the arrays, pydantic the metadata, so
a file from a colleague cannot run code. scikit-learn is needed only to train
(:mod:`handctl.p2gi.training`).

Loading checks what a damaged or foreign file would get wrong: a truncated or unreadable
archive, a missing array, shapes that do not chain, non-finite weights, a weights hash
that does not match the metadata, and a feature schema other than the one the caller's
hand produces. Each raises :class:`ModelFileError` naming the file.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ..config import VersionedModel
from ..errors import DataFileError
from .features import FeatureSchema

__all__ = ["MLP", "ModelMeta", "ModelFileError", "weights_sha256"]

F = NDArray[np.float64]


class ModelFileError(DataFileError):
    """A P2GI model file is missing, damaged or made for other features; retrain it with
    ``handctl p2gi train`` or pass the right hand description."""


class ModelMeta(VersionedModel):
    """The JSON half of a model file.

    :ivar task: ``"posture"`` (a classifier over ``classes``) or ``"shape"`` (a regressor
        over ``outputs``).
    :ivar hidden_layers: the hidden layer sizes (five, as in seed 000).
    :ivar x_mean: and ``x_scale``: the input standardisation (per feature).
    :ivar y_mean: and ``y_scale``: the output standardisation of a regressor.
    :ivar residual_sd: a regressor's residual standard deviation per output on held-out
        training data (units of the outputs; used as the tracker's measurement noise).
    :ivar data_sha256: hash of the training arrays; ``weights_sha256`` of the weights.
    """

    SCHEMA = "p2gi-model"
    SCHEMA_VERSION = 1

    task: Literal["posture", "shape"]
    features: FeatureSchema
    hidden_layers: tuple[int, ...] = Field(min_length=1)
    activation: Literal["relu"] = "relu"
    classes: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    x_mean: tuple[float, ...]
    x_scale: tuple[float, ...]
    y_mean: tuple[float, ...] = ()
    y_scale: tuple[float, ...] = ()
    residual_sd: tuple[float, ...] = ()
    training_seed: int = 0
    training: dict[str, str | int | float] = Field(default_factory=dict)
    n_samples: int = 0
    data_sha256: str = ""
    weights_sha256: str = ""


def weights_sha256(weights: list[F], biases: list[F]) -> str:
    """SHA-256 over the layers' float64 bytes in order (W0, b0, W1, b1, ...)."""
    h = hashlib.sha256()
    for w, b in zip(weights, biases, strict=True):
        h.update(np.ascontiguousarray(w, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(b, dtype="<f8").tobytes())
    return h.hexdigest()


class MLP:
    """A ReLU perceptron with standardised inputs (and outputs for a regressor).

    :param weights: per layer ``(n_in, n_out)``; :param biases: per layer ``(n_out,)``.
    :param meta: the metadata (checked against the weights).
    :raises ModelFileError: when the layers do not chain or contain non-finite values.
    """

    def __init__(self, weights: list[F], biases: list[F], meta: ModelMeta, *, source: str = "<memory>") -> None:
        self.meta = meta
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        self._check(source)
        self._x_mean = np.asarray(meta.x_mean)
        self._x_scale = np.asarray(meta.x_scale)
        self._y_mean = np.asarray(meta.y_mean) if meta.y_mean else None
        self._y_scale = np.asarray(meta.y_scale) if meta.y_scale else None

    def _check(self, source: str) -> None:
        m = self.meta
        if len(self.weights) != len(m.hidden_layers) + 1 or len(self.biases) != len(self.weights):
            raise ModelFileError(f"{source}: {len(self.weights)} weight arrays for {len(m.hidden_layers)} hidden layers "
                                 f"(expected {len(m.hidden_layers) + 1})")
        n_in = m.features.size
        if len(m.x_mean) != n_in or len(m.x_scale) != n_in:
            raise ModelFileError(f"{source}: scaler has {len(m.x_mean)} entries, the feature schema {n_in} columns")
        n_out = len(m.classes) if m.task == "posture" else len(m.outputs)
        sizes = [n_in, *m.hidden_layers, n_out]
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.shape != (sizes[i], sizes[i + 1]) or b.shape != (sizes[i + 1],):
                raise ModelFileError(f"{source}: layer {i} has shapes {w.shape}, {b.shape}; "
                                     f"expected ({sizes[i]}, {sizes[i + 1]}), ({sizes[i + 1]},)")
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise ModelFileError(f"{source}: layer {i} holds NaN or infinite weights")
        if not np.all(np.isfinite(m.x_mean + m.x_scale + m.y_mean + m.y_scale)) or min(m.x_scale) <= 0:
            raise ModelFileError(f"{source}: the scaler holds NaN, infinite or non-positive values")
        if m.task == "shape" and (len(m.y_mean) != n_out or len(m.y_scale) != n_out):
            raise ModelFileError(f"{source}: output scaler has {len(m.y_mean)} entries for {n_out} outputs")

    # -- inference ------------------------------------------------------------------
    def _forward(self, x: F) -> F:
        # the same ufunc calls as ``h @ w + b`` then ReLU, written in place into the
        # product's own result (no new array per operation)
        h = np.subtract(x, self._x_mean)
        np.divide(h, self._x_scale, out=h)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = np.matmul(h, w)
            np.add(h, b, out=h)
            if i < last:
                np.maximum(h, 0.0, out=h)
        return h

    @staticmethod
    def _rows(x: ArrayLike) -> F:
        # ``np.atleast_2d(np.asarray(x, dtype=np.float64))`` without the wrappers for the
        # common case, one float64 input vector (a view, as atleast_2d gives)
        if type(x) is np.ndarray and x.dtype == np.float64:
            return x[None, :] if x.ndim == 1 else np.atleast_2d(x)
        return np.atleast_2d(np.asarray(x, dtype=np.float64))

    def predict_proba(self, x: ArrayLike) -> F:
        """Class probabilities (B, C) (softmax; a binary sklearn output is expanded)."""
        z = self._forward(self._rows(x))
        np.subtract(z, np.maximum.reduce(z, axis=1, keepdims=True), out=z)
        e = np.exp(z)  # out of place, as before: a vectorised exp may take another path in place
        np.divide(e, np.add.reduce(e, axis=1, keepdims=True), out=e)
        return e

    def predict(self, x: ArrayLike) -> F:
        """A regressor's outputs (B, K) in their units."""
        z = self._forward(self._rows(x))
        assert self._y_mean is not None and self._y_scale is not None
        np.multiply(z, self._y_scale, out=z)
        np.add(z, self._y_mean, out=z)
        return z

    def check_schema(self, expected: FeatureSchema, *, source: str = "<memory>") -> None:
        """:raises ModelFileError: when the model's feature schema is not ``expected``."""
        if self.meta.features != expected:
            got = self.meta.features
            raise ModelFileError(f"{source}: model made for features {got.kind} v{got.version} over "
                                 f"{len(got.sensors)} sensors / {len(got.joints)} joints, this hand produces "
                                 f"{expected.kind} v{expected.version} over {len(expected.sensors)} / "
                                 f"{len(expected.joints)}; retrain with 'handctl p2gi train' for this hand")

    # -- files ----------------------------------------------------------------------
    def save(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.npz`` and ``<stem>.json``; the JSON gets the weights hash.

        :raises ModelFileError: when a file cannot be written.
        """
        stem = Path(stem)
        arrays: dict[str, F] = {}
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            arrays[f"W{i}"] = w
            arrays[f"b{i}"] = b
        self.meta.weights_sha256 = weights_sha256(self.weights, self.biases)
        buf = io.BytesIO()
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        npz, js = stem.with_suffix(".npz"), stem.with_suffix(".json")
        try:
            npz.write_bytes(buf.getvalue())
        except OSError as exc:
            raise ModelFileError(f"{npz}: cannot write ({exc.strerror or exc})") from exc
        try:
            self.meta.save(js)
        except DataFileError as exc:
            raise ModelFileError(str(exc)) from exc
        return npz, js

    @classmethod
    def load(cls, stem: str | Path, expected: FeatureSchema | None = None) -> MLP:
        """Read a model written by :meth:`save` (``stem`` with or without a suffix).

        :param expected: the feature schema the caller will feed; checked when given.
        :raises ModelFileError: for a missing, truncated, inconsistent or foreign file.
        """
        base = Path(stem)
        if base.suffix in (".npz", ".json"):
            base = base.with_suffix("")
        npz, js = base.with_suffix(".npz"), base.with_suffix(".json")
        try:
            meta = ModelMeta.load(js)
        except DataFileError as exc:
            raise ModelFileError(str(exc)) from exc
        try:
            raw = npz.read_bytes()
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                n = len(meta.hidden_layers) + 1
                missing = [k for i in range(n) for k in (f"W{i}", f"b{i}") if k not in z.files]
                if missing:
                    raise ModelFileError(f"{npz}: missing arrays {missing}")
                weights = [np.asarray(z[f"W{i}"], dtype=np.float64) for i in range(n)]
                biases = [np.asarray(z[f"b{i}"], dtype=np.float64) for i in range(n)]
        except ModelFileError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
            raise ModelFileError(f"{npz}: not a readable weights archive ({exc}); it may be truncated") from exc
        model = cls(weights, biases, meta, source=str(npz))
        if meta.weights_sha256 and weights_sha256(weights, biases) != meta.weights_sha256:
            raise ModelFileError(f"{npz}: weights do not match the hash in {js.name} (a file was changed or mixed up)")
        if expected is not None:
            model.check_schema(expected, source=str(js))
        return model

    def to_dict(self) -> dict[str, object]:
        """The metadata as JSON-able data (for reports)."""
        return dict(json.loads(self.meta.model_dump_json()))
