"""What ships is what the experiments say they fitted."""

from __future__ import annotations

import numpy as np

from mocapfill.ensemble.config import CONFIG
from mocapfill.ensemble.blend_model import FEATURES, shipped_blend
from mocapfill.shipped import BLEND, shipped

#: How far the same code's fingerprint features (log cm) may lie from the stored ones: they carry the round-off of the
#: CPU they ran on (BLAS kernels, numpy's SIMD loops). Measured 2026-12-25 on the card's own machine (an AMD EPYC,
#: AVX-512, OpenBLAS's default kernel there): 0 with the default kernel and Haswell's, 0.0113 with OPENBLAS_CORETYPE=
#: SkylakeX or Sandybridge (43 of pca's disagreement and probe-score features, one of rigid's past 2e-3); before
#: pca kept no axes past the rank of its PCA with the marker zeroed (fills/pca.py's docstring) those kernels moved
#: pca's probe score of one kind of gap by 0.14-0.56. A changed member still moves far more than this: pca's
#: min_cum_sv 0.99 -> 0.985 moves 158 of pca's features past it, by up to 0.86, and 13-56 of every other member's.
CPU_ROUND_OFF = 0.02
#: The same for the online blend's stream (causal fills, no pca): measured 2026-12-25 on the card's machine, 0 with the
#: default kernel, 3e-6 with SkylakeX, 9e-6 with Sandybridge.
ONLINE_ROUND_OFF = 1e-4


def test_the_shipped_blend_was_fitted_on_the_first_stage_as_it_is():
    """The shipped blend's card holds the first stage's features on the shipped sample, as
    benchmarks.blend_cv computed them (``evaluation.fingerprints``) when it fitted the blend: a
    change to a member, the probes or the features since then must refit it (``python -m
    benchmarks.blend_cv --write``)."""
    from mocapfill.evaluation.fingerprints import blend_fingerprint as fingerprint

    model = shipped_blend()
    assert set(model.members) == set(CONFIG.members)
    stored = model.card["fingerprint"]
    now = fingerprint()
    assert set(stored) == set(now)
    for member in now:
        a = np.array(stored[member], dtype=float)
        b = np.array(now[member], dtype=float)
        assert a.shape == b.shape == (a.shape[0], len(FEATURES))
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=member)
        np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], atol=CPU_ROUND_OFF, err_msg=member)


def test_the_shipped_blend_has_its_card():
    card = shipped(BLEND).with_suffix(".md").read_text()
    model = shipped_blend()
    assert model.card["commit"] in card and "leave-one-subject-out" in card.lower()
    assert model.card["subjects"] == ["02", "85", "135", "HDM bd", "HDM dg", "MOTEK ballet"]


def test_the_shipped_uncertainty_calibrates_every_member_of_the_default_fill():
    """σ is scaled per method (ensemble.uncertainty): a member added without refitting the
    uncertainty model (``python -m benchmarks.uncertainty_cv --write``) would have none."""
    from mocapfill.ensemble.uncertainty import shipped_uncertainty

    scale = shipped_uncertainty().scale
    assert set(scale) == {"auto", *CONFIG.members}
    assert all(0.3 < v < 3.0 for v in scale.values())


def test_the_shipped_online_blend_was_fitted_on_the_stream_as_it_is():
    """The online blend's card holds the stream's features on the shipped sample as
    benchmarks.online_blend computed them (``evaluation.fingerprints``) when it fitted the
    weights: a change to the stream (either member, a feature) since then must refit it
    (``python -m benchmarks.online_blend --write``)."""
    from mocapfill.evaluation.fingerprints import online_blend_fingerprint as fingerprint
    from mocapfill.ensemble.online_model import shipped_online_blend
    from mocapfill.shipped import ONLINE_BLEND, shipped

    model = shipped_online_blend()
    a = np.array(model.card["fingerprint"], dtype=float)
    b = np.array(fingerprint(), dtype=float)
    assert a.shape == b.shape and len(a) == 100
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], atol=ONLINE_ROUND_OFF)
    card = shipped(ONLINE_BLEND).with_suffix(".md").read_text()
    assert model.card["commit"] in card and "leave-one-subject-out" in card.lower()


def test_the_shipped_gap_network_never_saw_the_scored_subjects_and_the_models_fit_in_30_mb():
    """The gap network's figures on the six subjects' takes are called unseen
    (benchmarks.bidir_net): its card must say it trained on none of them; and everything the
    package ships as a model stays within the issue's 30 MB."""
    from mocapfill.shipped import BIDIR, shipped
    from mocapfill.nn.bidir import load_bidir
    from mocapfill.nn.bidir_windows import HELD_OUT

    path = shipped(BIDIR)
    model = load_bidir(path)
    assert "02" in model.card["held_out"] and set(HELD_OUT) <= set(model.card["held_out"])
    assert "no marker take at all" in path.with_suffix(".md").read_text()
    assert len(model.labels) == 41
    total = sum(p.stat().st_size for p in path.parent.iterdir() if p.suffix in (".pt", ".json"))
    assert total <= 30e6
