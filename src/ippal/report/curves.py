"""Active-learning curves: segmentation quality against the label cost (labelled images or pixels; matplotlib)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

PANELS = (("miou", "mIoU"), ("accuracy", "pixel accuracy"), ("f1", "macro F1"), ("ece", "ECE (lower is better)"))

X_LABELS = {"labelled_images": "labelled images", "labelled_pixels": "labelled pixels (human)"}
"""Row key of a label cost -> its axis label."""


def curve_figure_png(
    series: Mapping[str, Sequence[Mapping[str, float]]],
    title: str,
    bands: Mapping[str, Sequence[Mapping[str, float]]] | None = None,
    span: tuple[float, float] | None = None,
    x_key: str = "labelled_images",
) -> bytes:
    """PNG bytes of a 2 x 2 figure (mIoU, accuracy, F1, ECE vs the label cost ``x_key``).

    Args:
        series: name -> rows with ``x_key`` and the metric keys.
        bands: optional name -> rows of half widths (same keys: standard deviations, interval half
            widths), drawn as shaded bands mean +- half.
        span: optional range of ``x_key`` (e.g. a common AUC range), shaded grey on every panel.
        x_key: the row key on the x axis: ``labelled_images`` or ``labelled_pixels`` (human pixels).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), dpi=100)
    for ax, (key, label) in zip(axes.ravel(), PANELS, strict=True):
        for name, rows in series.items():
            x = np.array([r[x_key] for r in rows], float)
            y = np.array([r.get(key, np.nan) for r in rows], float)
            (line,) = ax.plot(x, y, marker="o", markersize=3, label=name)
            if bands and name in bands:
                s = np.array([r.get(key, np.nan) for r in bands[name]], float)
                ax.fill_between(x, y - s, y + s, color=line.get_color(), alpha=0.18, linewidth=0)
        if span is not None:
            ax.axvspan(*span, color="grey", alpha=0.08, linewidth=0, label="common AUC range")
        ax.set_xlabel(X_LABELS.get(x_key, x_key))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if axes[0, 0].get_legend_handles_labels()[0]:  # nothing drawn (no curve recorded the cost): no legend
        axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def per_class_figure_png(
    rows: Sequence[Mapping], classes: Sequence[str], title: str, x_key: str = "labelled_images"
) -> bytes:
    """PNG bytes of one panel: each class's test IoU against the label cost ``x_key``.

    Args:
        rows: evaluation rows with ``x_key`` (``labelled_images`` or ``labelled_pixels``) and
            ``per_class_iou`` (class name -> IoU; NaN for a class absent from the test set, drawn as a gap).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    x = np.array([r[x_key] for r in rows], float)
    for name in classes:
        y = np.array([r["per_class_iou"].get(name, np.nan) for r in rows], float)
        ax.plot(x, y, marker="o", markersize=3, label=name)
    ax.set_xlabel(X_LABELS.get(x_key, x_key))
    ax.set_ylabel("test IoU")
    ax.set_ylim(0.0, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax.set_title(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def area_under_curve(labelled: Sequence[float], values: Sequence[float]) -> float:
    """Trapezoidal area under a metric curve divided by the range of its label cost (a mean level).

    ``labelled``: (N,) the label cost at each point (labelled images, or human pixels), increasing.
    """
    x = np.asarray(labelled, float)
    y = np.asarray(values, float)
    if len(x) < 2 or x[-1] <= x[0]:
        return float(y[-1]) if len(y) else float("nan")
    return float(np.trapezoid(y, x) / (x[-1] - x[0]))


def mean_level(
    labelled: Sequence[float], values: Sequence[float], lo: float, hi: float, unit: str = "labelled images"
) -> float:
    """The mean level of a measured curve over ``[lo, hi]`` of its label cost (a common range of curves).

    Trapezoids on the measured points inside the range; the curve's value at ``lo`` and ``hi`` is
    interpolated linearly between the two measured points around it, never extrapolated. NaN values
    (a metric a row lacks) make the result NaN.

    Args:
        labelled: (N,) label cost at each measured point (labelled images, or human pixels), increasing.
        values: (N,) the metric at each point.
        lo, hi: the range, inside ``[labelled[0], labelled[-1]]``; ``lo == hi`` gives the value there.
        unit: what ``labelled`` counts, for the error messages.

    Raises:
        ValueError: the range leaves the measured points (extrapolation) or ``lo > hi``.
    """
    x = np.asarray(labelled, float)
    y = np.asarray(values, float)
    if len(x) == 0 or lo > hi or lo < x[0] or hi > x[-1]:
        measured = f"[{x[0]:g}, {x[-1]:g}]" if len(x) else "no points"
        raise ValueError(f"range [{lo:g}, {hi:g}] is not inside the measured {unit} {measured}")
    if np.any(np.diff(x) < 0):
        raise ValueError(f"{unit} must not decrease along the curve, got {x.tolist()}")
    if hi == lo:
        return float(np.interp(lo, x, y))
    inside = (x > lo) & (x < hi)
    xs = np.concatenate([[lo], x[inside], [hi]])
    ys = np.concatenate([[np.interp(lo, x, y)], y[inside], [np.interp(hi, x, y)]])
    return float(np.trapezoid(ys, xs) / (hi - lo))


def images_to_reach(labelled: Sequence[float], values: Sequence[float], target: float) -> float | None:
    """The label cost (labelled images, or human pixels) at the first *measured* point after the start whose
    value is ``>= target``.

    Never interpolated between points, and never the 0-cost point (the pre-trained network, which no
    planner collected); None when no later point reaches ``target``.
    """
    for x, y in zip(labelled, values, strict=True):
        if x > 0 and y >= target:
            return float(x)
    return None
