"""Colourings shared by every output that draws a cloud: one colour per segment (the same
in `hybrid segment`, `hybrid label`, the PNG views and the HTML report), and the error
colouring of a labeling against ground truth.

Only numpy is imported, so the command line can use these without the plotting stack.
"""

from __future__ import annotations

import numpy as np

from hybrid.data.taxonomy import Taxonomy

#: Colour of points outside every segment (removed by the sparse filter).
UNASSIGNED_COLOR: tuple[int, int, int] = (0, 0, 0)
#: Error colouring: points whose prediction differs from the truth.
ERROR_COLOR: tuple[int, int, int] = (230, 25, 75)
#: Error colouring: points predicted right, greyed so that the errors stand out.
CORRECT_COLOR: tuple[int, int, int] = (190, 190, 190)
#: Error colouring: points without ground truth (label -1), not scored; near the white
#: background so they recede.
UNLABELLED_COLOR: tuple[int, int, int] = (235, 235, 235)


def segment_colors(point_segment: np.ndarray) -> np.ndarray:
    """A fixed pseudo-random colour per segment id (same id, same colour, any cloud).

    The colour is a hash of the id alone (Fibonacci hashing), so a segment keeps its
    colour whatever the other segments are, and no palette has to be sized or seeded.

    Parameters
    ----------
    point_segment : ndarray of shape (n_points,), int
        Segment ids, -1 = unassigned (gets :data:`UNASSIGNED_COLOR`).

    Returns
    -------
    ndarray of shape (n_points, 3), uint8
        Channels in 48-255 for segments, so none is confused with unassigned black.

    Examples
    --------
    >>> segment_colors(np.array([-1, 0, 0]))[:, 0].tolist()
    [0, 146, 146]
    """
    ids = np.asarray(point_segment, np.int64)
    with np.errstate(over="ignore"):
        h = (ids.astype(np.uint64) + np.uint64(1)) * np.uint64(0x9E3779B97F4A7C15)
    channels = [(h >> np.uint64(shift)) & np.uint64(0xFF) for shift in (40, 48, 56)]
    rgb = (48 + np.stack(channels, axis=1) * 207 // 255).astype(np.uint8)
    rgb[ids < 0] = UNASSIGNED_COLOR
    return rgb.reshape(ids.shape + (3,))


def class_colors(labels: np.ndarray, taxonomy: Taxonomy) -> np.ndarray:
    """The taxonomy's colour of each point's class; unlabelled points (-1) get
    :data:`UNLABELLED_COLOR`.

    Parameters
    ----------
    labels : ndarray of shape (n_points,), int
        Class indices into ``taxonomy.classes``, -1 = unlabelled.
    taxonomy : Taxonomy

    Returns
    -------
    ndarray of shape (n_points, 3), uint8
    """
    labels = np.asarray(labels, np.int64)
    table = np.vstack([taxonomy.color_table(), np.array(UNLABELLED_COLOR, np.uint8)])
    return table[np.where(labels < 0, len(table) - 1, labels)]


def error_colors(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Colour each point by whether its predicted class is right.

    Parameters
    ----------
    predicted : ndarray of shape (n_points,), int
        Predicted class per point.
    truth : ndarray of shape (n_points,), int
        True class per point; -1 = unlabelled.

    Returns
    -------
    ndarray of shape (n_points, 3), uint8
        :data:`ERROR_COLOR` where ``predicted != truth`` (labelled points),
        :data:`CORRECT_COLOR` where they agree, :data:`UNLABELLED_COLOR` where
        ``truth == -1``.

    Raises
    ------
    ValueError
        If the two arrays differ in shape.
    """
    predicted, truth = np.asarray(predicted), np.asarray(truth)
    if predicted.shape != truth.shape:
        raise ValueError(f"predicted and truth must have the same shape, got "
                         f"{predicted.shape} and {truth.shape}")
    palette = np.array([CORRECT_COLOR, ERROR_COLOR, UNLABELLED_COLOR], dtype=np.uint8)
    kind = np.where(truth < 0, 2, (predicted != truth).astype(np.int64))
    return palette[kind]
