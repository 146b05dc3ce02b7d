"""The default fill and the online default: every member fills, and a fitted model blends them.

The default fill: ``auto`` runs the members (:mod:`mocapfill.fills`'s fills and
:mod:`mocapfill.nn`'s networks) on the take and on ``probes`` of it, with the settings of
``config``; ``estimates`` holds what the first stage returns, ``gap_features`` what the blend
reads of each gap; ``blend_model`` is the model and its file, ``blend`` combines the
estimates by it, ``blend_fit`` and ``auto_fit`` fit it; ``constraints`` keeps rigid pairs'
distances, ``uncertainty`` gives each filled sample its σ. The online default: ``online`` is
the causal, frame-by-frame stream, ``online_model`` its weights and their file,
``online_fit`` their fit.
"""
