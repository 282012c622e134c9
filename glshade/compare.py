"""Parity metrics between two renders of one scene, and a difference heat-map.

SSIM comes from scikit-image, the ``compare`` extra (``pip install 'glshade[compare]'``),
imported when a comparison is made; without it ``Comparison.ssim`` is None and the
report says how to install it. Every other figure, PSNR included, is NumPy's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .image import Image

__all__ = ["Comparison", "compare", "SSIM_MISSING"]

SSIM_MISSING = "unavailable: needs scikit-image, pip install 'glshade[compare]'"


@dataclass(frozen=True)
class Comparison:
    """How two Images of the same scene differ (``compare``'s result).

    Colour figures are over pixels both images cover, on the float colour; ``max_lsb`` on
    the 8-bit one. ``dataclasses.asdict(comparison)`` gives the figures as a dict.

    Attributes
    ----------
    covered : int
        Pixels covered by either image.
    coverage_mismatch : int
        Pixels covered by one image only.
    coverage_mismatch_share : float
        ``coverage_mismatch / covered``.
    max_abs, mean_abs, rmse : float
        Largest, mean and root-mean-square absolute colour difference (per channel).
    max_lsb : int
        Largest 8-bit difference.
    outliers : int
        Pixels whose float colours differ by more than ``tol`` in some channel.
    tol : float
        The threshold of ``outliers``.
    depth_max_rel : float
        Largest camera-space depth difference relative to the second image's depth.
    psnr : float
        PSNR of the 8-bit images in dB (inf when identical).
    ssim : float or None
        SSIM of the 8-bit images (nan below 7 x 7 pixels); None when scikit-image, the
        ``compare`` extra, is not installed.
    """

    covered: int  # pixels covered by either
    coverage_mismatch: int
    coverage_mismatch_share: float
    max_abs: float
    mean_abs: float
    rmse: float
    max_lsb: int
    outliers: int
    tol: float
    depth_max_rel: float
    psnr: float
    ssim: float | None

    def table(self) -> str:
        """The figures as a two-column text table, one figure a line.

        Returns
        -------
        str
        """
        rows = [
            ("pixels covered (either)", f"{self.covered}"),
            (
                "coverage mismatches",
                f"{self.coverage_mismatch} ({100 * self.coverage_mismatch_share:.4f}% of covered)",
            ),
            ("max |difference|", f"{self.max_abs:.3g}"),
            ("mean |difference|", f"{self.mean_abs:.3g}"),
            ("RMSE", f"{self.rmse:.3g}"),
            (f"pixels above {self.tol:g}", f"{self.outliers}"),
            ("8-bit max difference", f"{self.max_lsb} LSB"),
            ("depth max relative diff.", f"{self.depth_max_rel:.3g}"),
            ("PSNR (8-bit range)", f"{self.psnr:.2f} dB"),
            ("SSIM", SSIM_MISSING if self.ssim is None else f"{self.ssim:.6f}"),
        ]
        width = max(len(r[0]) for r in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def compare(a: Image, b: Image, tol: float = 1e-4) -> Comparison:
    """Compare two renders of one scene: coverage, colour, depth, PSNR and SSIM.

    Parameters
    ----------
    a, b : Image
        The two renders, of the same size; ``b`` is the reference for relative depth.
    tol : float
        Colour difference above which a pixel counts as an outlier.

    Returns
    -------
    Comparison
        Its ``ssim`` None when scikit-image (``pip install 'glshade[compare]'``) is not
        installed.

    Raises
    ------
    ValueError
        When the sizes differ.

    Examples
    --------
    >>> import numpy as np
    >>> from glshade.image import Image
    >>> def flat(value):
    ...     return Image(np.full((8, 8, 3), value, np.float32), np.ones((8, 8), bool),
    ...                  np.ones((8, 8), np.float32))
    >>> c = compare(flat(0.25), flat(0.25 + 1 / 255))
    >>> c.coverage_mismatch, c.max_lsb, round(c.max_abs, 4)
    (0, 1, 0.0039)
    """
    if a.shape != b.shape:
        raise ValueError(f"b: shape {b.shape} differs from a's {a.shape}")
    both = a.mask & b.mask
    either = a.mask | b.mask
    mismatch = int((a.mask != b.mask).sum())
    diff = np.abs(a.color.astype(np.float64) - b.color.astype(np.float64))[both]
    lsb = np.abs(a.to_uint8().astype(np.int16) - b.to_uint8().astype(np.int16))[both]
    da, db = a.depth[both].astype(np.float64), b.depth[both].astype(np.float64)
    ua, ub = a.to_uint8(), b.to_uint8()
    mse = float(np.mean((ua.astype(np.float64) - ub.astype(np.float64)) ** 2))
    psnr = 10.0 * np.log10(255.0**2 / mse) if mse > 0 else float("inf")  # as skimage's
    ssim = _ssim(ua, ub) if min(a.shape) >= 7 else float("nan")
    n = int(either.sum())
    return Comparison(
        covered=n,
        coverage_mismatch=mismatch,
        coverage_mismatch_share=mismatch / n if n else 0.0,
        max_abs=float(diff.max()) if diff.size else 0.0,
        mean_abs=float(diff.mean()) if diff.size else 0.0,
        rmse=float(np.sqrt((diff**2).mean())) if diff.size else 0.0,
        max_lsb=int(lsb.max()) if lsb.size else 0,
        outliers=int((diff.max(axis=1) > tol).sum()) if diff.size else 0,
        tol=tol,
        depth_max_rel=float((np.abs(da - db) / np.maximum(np.abs(db), 1e-30)).max())
        if da.size
        else 0.0,
        psnr=float(psnr),
        ssim=ssim,
    )


def _ssim(ua: np.ndarray, ub: np.ndarray) -> float | None:
    """scikit-image's SSIM over the three channels, or None without the extra."""
    try:
        from skimage.metrics import structural_similarity
    except ImportError:  # also a module set to None in sys.modules
        return None
    return float(structural_similarity(ua, ub, channel_axis=2, data_range=255))  # type: ignore[no-untyped-call]


def heatmap(a: Image, b: Image, scale: float | None = None) -> np.ndarray:
    """A difference image: black where equal, through red, to yellow at ``scale``.

    The colour is the largest channel's |a - b| on pixels both cover; coverage mismatches
    are cyan.

    Parameters
    ----------
    a, b : Image
        The two renders, of the same size.
    scale : float, optional
        The difference shown as yellow (default: the largest difference).

    Returns
    -------
    numpy.ndarray
        (M, N, 3) uint8, rows top to bottom.
    """
    d = np.abs(a.color.astype(np.float64) - b.color.astype(np.float64)).max(axis=2)
    d[~(a.mask & b.mask)] = 0.0
    top = scale if scale else max(float(d.max()), 1e-30)
    t = np.clip(d / top, 0.0, 1.0)
    out = np.stack([np.clip(2 * t, 0, 1), np.clip(2 * t - 1, 0, 1), np.zeros_like(t)], axis=2)
    out[a.mask != b.mask] = (0.0, 1.0, 1.0)
    return np.rint(out * 255).astype(np.uint8)
