"""The default fill and the online default: every member fills, and a fitted model blends them.

``auto`` runs the members (:mod:`mocapfill.fill`'s fills and :mod:`mocapfill.nn`'s networks)
on the take and on ``probes`` of it; ``blend`` holds the gaps' features, the blend model, its
fit and the combining; ``constraints`` keeps rigid pairs' distances, ``uncertainty`` gives
each filled sample its σ; ``online`` is the causal, frame-by-frame blend.
"""
