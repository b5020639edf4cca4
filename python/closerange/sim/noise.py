"""Sensor noise on rendered range images, vectorised (no per-pixel Python loops)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from closerange.sim.scene import DepthNoise


def incidence_cosine(value: npt.NDArray[np.floating], rays: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
    """|cos| of the angle between each ray and the surface normal estimated from the range
    image by central differences, (H, W) float64; NaN where a neighbour is missing.
    value (H, W) [m] (z-depth for cameras with rays of z = 1, distance for unit rays),
    rays (H, W, 3). Depth discontinuities read as grazing surfaces (edge dropouts)."""
    if value.shape[0] < 2 or value.shape[1] < 2:
        return np.ones(value.shape)
    z = np.asarray(value, np.float32)
    r = [np.ascontiguousarray(rays[..., k], np.float32) for k in range(3)]
    p = [z * rk for rk in r]
    du = [np.gradient(pk, axis=1) for pk in p]
    dv = [np.gradient(pk, axis=0) for pk in p]
    n = [du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2], du[0] * dv[1] - du[1] * dv[0]]
    dot = n[0] * r[0] + n[1] * r[1] + n[2] * r[2]
    norm = np.sqrt((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]))
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine: npt.NDArray[np.float64] = (np.abs(dot) / norm).astype(np.float64)
    return cosine


def depth_camera_noise(
    z: npt.NDArray[np.floating], rays: npt.NDArray[np.floating], model: DepthNoise, rng: np.random.Generator
) -> npt.NDArray[np.float64]:
    """Kinect-class noise on a z-depth image (H, W) float [m], NaN = nothing: drops pixels seen
    at incidence steeper than model.grazing_angle, perturbs the disparity f·b/z with Gaussian
    noise and quantises it in steps of model.disparity_step. Returns float64 with NaN = no return."""
    z64 = np.asarray(z, np.float64)
    out: npt.NDArray[np.float64] = z64.copy()
    cos = incidence_cosine(z64, rays)
    with np.errstate(invalid="ignore"):
        grazing = cos < math.cos(math.radians(model.grazing_angle))
    out[grazing] = np.nan
    valid = np.isfinite(out)
    fb = model.focal * model.baseline
    disparity = fb / out[valid] + rng.normal(0.0, model.disparity_sigma, int(valid.sum()))
    if model.disparity_step > 0:
        disparity = np.round(disparity / model.disparity_step) * model.disparity_step
    with np.errstate(divide="ignore"):
        noisy = np.where(disparity > 0, fb / np.maximum(disparity, 1e-12), np.nan)
    out[valid] = noisy
    return out


def range_noise(r: npt.NDArray[np.floating], sigma: float, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """Gaussian noise of std sigma [m] on ranges (any shape), NaN kept."""
    r64 = np.asarray(r, np.float64)
    if sigma <= 0:
        copy: npt.NDArray[np.float64] = r64.copy()
        return copy
    out: npt.NDArray[np.float64] = r64 + rng.normal(0.0, sigma, r64.shape)
    out[~np.isfinite(r64)] = np.nan
    return np.maximum(out, 0.0, where=np.isfinite(out), out=out)
