"""Which of a take's points a model's markers are: the names a model learns, and its markers
found in a take by name (any case), or why not.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import MarkerSetMismatch
from ..motion import Motion


def model_markers(motion: Motion) -> list[str]:
    """The marker names of a take that a model learns: its labelled marker points.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> names = model_markers(take)
    >>> len(names), names[:4]
    (41, ['LFWT', 'RFWT', 'LBWT', 'RBWT'])
    """
    return [motion.names[i] for i in np.flatnonzero(motion.fillable)]


def match_markers(motion: Motion, labels: Sequence[str], what: str = "model") -> list[int]:
    """Point indices of ``labels`` in a take; :class:`MarkerSetMismatch` names the markers
    missing, extra or twice there.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> match_markers(take, ["RFWT", "lfwt"])
    Traceback (most recent call last):
    ...
    mocapfill.errors.MarkerSetMismatch: markers do not match the model: 39 markers the model does not know: LBWT, ...
    >>> match_markers(take, list(reversed(take.names)))[:3]
    [40, 39, 38]
    """
    have: dict[str, int] = {}
    for i in np.flatnonzero(motion.fillable):
        name = motion.names[i].upper()
        if name in have:
            raise MarkerSetMismatch(what, duplicated=(f"{motion.names[i]} (points {have[name] + 1} and {i + 1})",))
        have[name] = int(i)
    want = [lab.upper() for lab in labels]
    missing = [lab for lab in labels if lab.upper() not in have]
    extra = [motion.names[i] for k, i in have.items() if k not in set(want)]
    if missing or extra:
        raise MarkerSetMismatch(what, missing=missing, extra=extra)
    return [have[w] for w in want]
