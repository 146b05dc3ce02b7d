"""How should the default fill probe the user's take for each method's error on it?

    .venv/bin/python benchmarks/take_probes.py [--seeds 2]
    .venv/bin/python benchmarks/take_probes.py --blend-set    # choose_blend.py's short-gap takes and seeds
    .venv/bin/python benchmarks/take_probes.py --short-set --seeds 3 --cases r20 l3 l30 rec
    .venv/bin/python benchmarks/take_probes.py --long-set --cases l3 g100 g200

``AutoFill`` cuts copies of the take's own gaps into observed samples, has every method fill
them, and moves each method's validation σ towards its error there (``fill.auto``). Compared:

- other markers (before): the whole gap pattern moved to other markers (a permutation) and
  rolled in time, cut where it met real gaps, each cut run counted for its own kind of gap in
  the probed take;
- own markers, copy's kind: copies on the gaps' own markers (one time shift per probe, whole,
  with an observed frame either side), counted for the copy's own kind in the probed take;
- own markers: the same, counted for the kind of the gap each copies;
- own markers, else another: the same, and a gap of 41 frames or more without room on
  its own marker copied onto another marker (a random pairing per probe), at the shifted
  frames or its own, counted for its source gap's kind;
- own markers, share 0.5: a random half of the gaps copied (``probe_share``);
- + rigidity pooled: as "else another", and a long gap's rigidity measure (``fill.rigid``)
  counts as evidence, 3 coordinates per frame it saw, against the rigid σ of its kind of gap
  (``AutoFill(rigidity_pooled=True)``) instead of replacing it;
- + other marker x 0.5: and a copy on another marker counts half as much per coordinate as
  one on its gap's own marker (``OTHER_MARKER_WEIGHT``);
- + rigid scale 0.75: and the rigidity measure scaled by 0.75 (``RIGIDITY_SCALE``), which
  choose_blend.py then preferred (1.004 against 1.007 for 1.0, l3 1.125 against 1.144 cm) and
  this script did not (below: g300 0.920 against 0.862, l30 3.75 against 3.70); kept at 1;
- + ends probed at the other end: as "+ other marker x 0.5", and a gap at one end of
  the take copied to the other end (``AutoFill(edge_probes=True)``), its evidence kept apart
  from that of gaps inside the take and starting from theirs;
- + a straying method's σ raised: and on a gap of 41 frames or more (at 120 Hz), the
  one method whose estimate is further from the others' blend than twice what its σ and
  theirs allow, and as far from at least two of them pairwise, gets the σ that explains the
  distance (``AutoFill._consistent``, ``CONSENSUS``);
- + each gap's own copies, prior N: and each gap's σ for every method pooled with the squared
  errors of that gap's own copies (same marker, same length), the kind's σ counting as N
  coordinates (``AutoFill._gap_sigma``, ``GAP_PRIOR`` = 100 ships);
- + other-marker copies S of those seen: and a probe's copies on other markers take at most
  the share S of the markers seen at any frame, the rest going to extra probes
  (``OTHER_MARKER_SHARE`` = 0.1 ships);
- + PCA's predictability: and PCA's σ on a long gap pooled with how well the gap's donors
  predict its marker in the take, held out (``PCAFill.predictability_``, ``PREDICTABILITY_SCALE``);
- + straying unless the gap's own copies back it: and the straying check leaves alone a method
  whose σ on the gap rests on the gap's own copies (``AutoFill(consensus_evidenced=True)``);
- + measures x share^β: and the rigidity and PCA measures multiplied by (gap length / frames
  its marker is seen)^β (``MEASURE_SLOPES``, benchmarks/measure_calibration.py).

Validation takes only, never 85_02: 02_01, HDM_dg, an 8 s crop of HDM_bd, an 810-frame crop of
85_12 (filled without the network, which trained on it) and three rendered motions held out of
the network's training. Cases r20, l3, l30 (evaluation.cases), g200 and g300 (5 markers with
one gap of 200 or 300 frames each, as the gap-duration protocol, evaluation.protocols; takes
too short skipped); ``--cases r3`` adds N(10, 5)-frame gaps over 3 % of the samples, ``rec`` the
gaps of a recording with real occlusions (choose_blend.mask_for). Seeds 0, 1. ``--long-set``:
810-frame crops (as long as 85_02, at 120 Hz) of the two long CMU takes, 85_12 at frames 0,
2500, 3600 and 135_02 at 0, 1400, 2800, 4200, filled without the network (which trained on
them); cases l3, g100, g200, where 85_02's results had the rigid fill and PCA ahead.

Printed per variant: the mean RMSE per case (cm, over takes and seeds), and the peers that
beat the default fill: (take, case, method) where the method's RMSE over the samples it
filled, mean over seeds, is below the default fill's over the same samples.

Measured (2 seeds; 7 takes, 5 peers: spline, rigid, kalman, pca, pattern). The first five rows
with blend factors (2, 3, 2), which choose_blend.py chose with the own-marker probes; with the
fallback to another marker it then chose (2, inf, 2), 1.003 against 1.003. The last four rows
with (2, inf, 2):

| probes | r20 | l3 | l30 | g200 | g300 | peers ahead |
|---|---|---|---|---|---|---|
| other markers (before) | 0.422 | 1.059 | 4.537 | 1.911 | 0.930 | 27 of 166 |
| own markers, copy's kind | 0.408 | 0.967 | 3.514 | 2.083 | 1.538 | 25 |
| own markers | 0.396 | 0.967 | 3.514 | 1.870 | 1.538 | 23 |
| own markers, else another | 0.404 | 0.847 | 3.870 | 1.839 | 0.900 | 17 |
| own markers, share 0.5 | 0.386 | 0.967 | 3.514 | 1.882 | 1.538 | 23 |
| own markers, else another, (2, inf, 2) | 0.399 | 0.847 | 3.870 | 1.839 | 0.900 | 17 |
| + rigidity pooled | 0.399 | 0.824 | 3.713 | 1.823 | 0.859 | 17 |
| + other marker x 0.5 (then shipped) | 0.398 | 0.792 | 3.702 | 1.826 | 0.862 | 17 |
| + rigid scale 0.75 | 0.398 | 0.793 | 3.746 | 1.831 | 0.920 | 19 |

The last step, with case rec too (the gaps of a recording with real occlusions,
numediart_03_rolling, laid onto the take: choose_blend.mask_for; 201 paired comparisons):

| probes | r20 | l3 | l30 | g200 | g300 | rec | peers ahead |
|---|---|---|---|---|---|---|---|
| + other marker x 0.5 | 0.398 | 0.792 | 3.702 | 1.826 | 0.862 | 3.472 | 22 of 201 |
| + ends probed at the other end, prior the validation σ | 0.377 | 0.792 | 3.702 | 1.826 | 0.862 | 3.262 | 21 |

The second row's σ for gaps at an end started from the kind's validation σ; on choose_blend.py's
short-gap takes and seeds (``--blend-set``) it lost: r3 0.200, r20 0.508, r30 0.724 against
0.194, 0.502, 0.711 without it (an end of the take has few gaps, their copies alone are noisy
evidence). Shipped: the σ of gaps at an end starts from that of the gaps inside, on the take
(the validation σ updated by their copies): --blend-set r3 0.200, r20 0.499, r30 0.712 (7 peers
ahead of 45, as without); cases r20 and rec of the takes above 0.382 and 3.271 (9 peers ahead of
70, against 10 without ends probed apart). Also tried: both parts starting from the kind's σ on
the take from all its copies (which counts the copies inside twice for the gaps inside):
--blend-set 0.197 / 0.496 / 0.706, r20 0.382, rec 3.265, but on docs/default-fill.md's takes
long gaps lost (85_02 l3 1.59 -> 1.61, HDM_dg l30 3.58 -> 3.92). Cases l3 to g300 not rerun.

(r3, an earlier run with factors (2, inf, 2): before 0.152, own markers 0.147.)

The straying method (``CONSENSUS``). On 13_11's 200-frame gaps (seed 1) PCA filled the front
head marker 14 cm off with a σ of 1.6 cm for that kind of gap, while the rigid, pattern and
network fills agreed within 3 cm; the blend took PCA and erred by 6.3 cm over the five gaps,
0.88 with PCA's σ raised to the 14 cm it strayed by. Measured on the takes above (2 seeds) and
on ``--short-set`` (3 seeds: 100-frame crops at 30 Hz of 02_01, HDM_bd, 85_12, 135_02 and the
three rendered takes, as short as the unseen ballet take and filled without the network),
against the row before (ends probed). Factor c: a method is checked when its mean squared
distance from the others' blend exceeds c² (its σ² + the blend's); odds: how many others it
must also be that far from pairwise; long: gaps of 41 frames or more (at 120 Hz) only; one:
at most one method raised per gap (else the worst, then the rest again):

| variant | l3 | l30 | g200 | g300 | rec | peers ahead | short r20 | l3 | l30 | rec | peers ahead |
|---|---|---|---|---|---|---|---|---|---|---|---|
| ends probed (before) | 0.792 | 3.702 | 1.826 | 0.862 | 3.271 | 16 of 166 | 1.664 | 0.813 | 4.971 | 3.025 | 26 of 200 |
| c 2 | 0.637 | 3.703 | 1.431 | 0.896 | 3.400 | 14 | 1.697 | 0.852 | 4.900 | 3.149 | 24 |
| c 3 | 0.855 | 3.702 | 1.438 | 0.862 | 3.150 | 13 | 1.748 | 0.801 | 4.925 | 3.097 | 26 |
| c 1.5 | 0.743 | 3.708 | 1.493 | 0.917 | 3.353 | 18 | 1.688 | 0.797 | 4.824 | 3.208 | 25 |
| c 2, long | | | | | 3.415 | | 1.682 | | | 3.140 | |
| c 3, long | | | | | 3.169 | | 1.728 | | | 3.086 | |
| c 2, odds 2 | 0.792 | 3.691 | 1.431 | 0.862 | 3.152 | 12 | 1.698 | 0.801 | 4.895 | 3.156 | 25 |
| c 3, odds 2 | 0.792 | 3.702 | 1.826 | 0.862 | 3.177 | 14 | 1.675 | 0.801 | 4.944 | 3.047 | 25 |
| c 2, odds 2, long | 0.792 | 3.691 | 1.431 | 0.862 | 3.167 | 12 | 1.679 | 0.801 | 4.895 | 3.146 | 25 |
| c 3, odds 2, long | 0.792 | 3.702 | 1.826 | 0.862 | 3.196 | 14 | 1.671 | 0.801 | 4.944 | 3.037 | 25 |
| c 2, odds 2, long, rigid with a rigidity measure never raised | 0.792 | 3.691 | 1.431 | 0.862 | 3.138 | 11 | 1.679 | 0.915 | 4.895 | 3.121 | 25 |
| c 2, odds 2, long, one (shipped) | 0.792 | 3.691 | 1.431 | 0.862 | 3.153 | 12 | 1.680 | 0.801 | 4.895 | 3.078 | 24 |

(empty: as the row above it without "long", those cases' gaps all being long.) The shipped
row has the lowest mean ratio to the row before over the nine case means (0.971; c 2, odds 2
0.975; c 3, odds 2, long 0.996) and is no worse on any of the first set's cases; on the short
set it loses r20 (+0.016 cm) and rec (+0.05), where 10-frame gaps at 30 Hz are 40 at 120 Hz
and rigid fills ahead of the others get outvoted by methods that share a failure (PCA and the
pattern fill following the same donors). On ``--blend-set``: r3 0.200, r20 0.486, r30 0.713 (6
peers ahead of 45) against 0.200, 0.499, 0.712 (7). Without "odds 2" the check raised PCA on a
14_37 head marker that it and the rigid fill, erring in opposite ways, had filled to 1.28 cm
together (2.82 alone). Also dropped: a smaller prior for the rigidity measure where fewer than
10 % of the other markers are missing (100 or 30 coordinates against 300; short set l3 0.813 ->
0.793 / 0.784, but the first set's l3 0.792 -> 0.800 / 0.809, g300 0.862 -> 0.861 / 0.898).

Then each gap's own copies (choose_blend.py's short-gap set too, ``--blend-set``; the row
before recomputed for r20, which the first set's table lacked):

| variant | r20 | l3 | l30 | g200 | g300 | rec | short r20 | l3 | l30 | rec | blend r3 | r20 | r30 |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
| a straying method's σ raised | 0.383 | 0.792 | 3.691 | 1.431 | 0.862 | 3.153 | 1.680 | 0.801 | 4.895 | 3.078 | 0.200 | 0.486 | 0.713 |
| + gap's own copies, prior 1000 | 0.380 | 0.792 | 3.691 | 1.427 | 0.862 | 3.133 | 1.681 | 0.801 | 4.895 | 3.078 | | | |
| + gap's own copies, prior 300 | 0.378 | 0.792 | 3.691 | 1.384 | 0.862 | 3.128 | 1.681 | 0.801 | 4.895 | 3.080 | 0.184 | 0.486 | 0.712 |
| + gap's own copies, prior 100 (then shipped) | 0.375 | 0.792 | 3.691 | 1.362 | 0.862 | 3.129 | 1.684 | 0.801 | 4.895 | 3.082 | 0.175 | 0.488 | 0.709 |

Peers ahead 17 / 24 / 6 (of 201 / 200 / 45) for the first row; 17 / 25 / 8 with prior 300; 16 /
25 / 6 with 100: mean ratio to the first row over the 13 case means 0.990 (300) and 0.985
(100). The gains are where a marker suits one method better than its kind says (200-frame
gaps, sparse short gaps); the short set's long gaps have no room for copies on their own
markers. (Tried before, with copies on other markers counted too: g300 0.86 -> 0.92.) On the
test take 85_02 (scripts/results, after the choice) the prior of 100 lost on the gap-duration
protocol's 100- and 200-frame gaps (0.93 -> 1.23, 1.20 -> 3.82 cm, one trial) and on rec (9.04
-> 9.31), and won on 20- and 40-frame gaps (0.21 -> 0.16, 0.82 -> 0.63). A copy's σ lowering a
method's below its kind's is what can go wrong there (one lucky copy), so a variant that lets
a gap's copies only raise σ was measured on the validation sets afterwards: prior 100 r20 0.379,
g200 1.437, rec 3.142, short r20 1.685, rec 3.053, blend r3 0.184, r20 0.490, r30 0.713 (19 / 25
/ 8 peers ahead); prior 300 0.380, 1.434, 3.143, 1.682, 3.080, 0.187, 0.488, 0.713 (18 / 25 / 8);
mean ratio 0.993, against 0.985 for the shipped, which stays.

Then the blackout (``OTHER_MARKER_SHARE``). A long occlusion of many markers in a short take
leaves no room for copies on its own markers, so they go onto the markers still seen, and,
placed together, at the occlusion's own frames: on the short set's l30 the probed take had
one to three of 41 markers seen there, and PCA's, Kalman's and the pattern fill's σ on the
take rose to 20-34 cm where their errors on the real gaps were 5-9 (85_12@30Hz+300: PCA σ 34
cm, actual 8.8; the spline, which needs no other marker, was rated about right and took
weight). Now a probe's copies on other markers take at most a share of the markers seen at
any frame (at least one), the rest going to extra probes (at most ``EXTRA_PROBE_FRAMES`` =
20 000 frames of them in all: none for a take over 10 000 frames, where a long gap rarely
lacks room; a cost bound, not a choice made here). Against the row before (2 / 3 seeds; first
set with rec; short set; --blend-set):

| variant | r20 | l3 | l30 | g200 | g300 | rec | short r20 | l3 | l30 | rec | blend r3 | r20 | r30 |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
| each gap's own copies, prior 100 (before) | 0.375 | 0.792 | 3.691 | 1.362 | 0.862 | 3.129 | 1.663 | 0.801 | 4.895 | 3.103 | 0.175 | 0.488 | 0.709 |
| at most 1 other-marker copy per frame | 0.365 | 0.804 | 3.655 | 1.344 | 0.891 | 3.108 | 1.663 | 0.804 | 4.376 | 3.108 | | | |
| at most 2 per frame | 0.365 | 0.804 | 3.709 | 1.348 | 0.911 | 3.060 | 1.663 | 0.794 | 4.398 | 3.126 | | | |
| share 0.5 of those seen | 0.365 | 0.792 | 3.656 | 1.362 | 0.862 | 3.079 | 1.663 | 0.801 | 4.559 | 3.127 | | | |
| share 0.25 | 0.365 | 0.792 | 3.709 | 1.362 | 0.862 | 3.083 | 1.663 | 0.801 | 4.398 | 3.127 | | | |
| share 0.1 (ships) | 0.365 | 0.792 | 3.655 | 1.348 | 0.801 | 3.037 | 1.663 | 0.801 | 4.376 | 3.127 | 0.175 | 0.488 | 0.711 |

Peers ahead 16 / 23 / 6 (of 201 / 200 / 45) before, 15 / 17 / 6 with the share of 0.1 (the
short set's l30 losses to PCA and the rigid fill mostly gone). Mean ratio to the row before over
the ten case means of the first two sets: 0.976 (0.1), 0.987 (0.25), 0.989 (0.5), 0.989 (1 per
frame). The fixed counts (1 or 2 per frame whatever the number seen) were a variant not kept;
with about 38 markers seen, 0.1 allows 3 at once, and the fixed 1 cost the first set's l3 and
g300 (more probes, each with fewer copies, no blackout to undo there). r20 moves because a
short take's merged random gaps can reach 41 frames without room. Cost: 02_01's l30 fill 1.0 ->
6.0 s (15 probes instead of 2), the 810-frame 85_12 crop's 2.2 -> 11.7 s, its rec 3.4 -> 8.8 s
(this machine, one thread).

Tried after it and dropped: blend weights from the correlation of the methods' errors on the
take's probes (w ∝ C⁻¹1, C the errors' second moments σ_m σ_n r_mn per kind of gap, each r
shrunk towards 0 by N coordinates of evidence, negative weights dropped; a variant of this
script, not kept): N = 300: r20 0.359, l3 0.822, l30 3.729, g200 1.279, g300 0.797, rec 3.033,
short set 1.671, 0.803, 4.374, 3.164 (16 / 22 peers ahead); N = 3000: 0.361, 0.805, 3.731,
1.320, 0.798, 2.991, short 1.662, 0.801, 4.351, 3.132 (15 / 19); mean ratio to the shipped
row 1.000 and 0.998. The errors of short crowded gaps correlate at 0.7-0.98 between every pair
of methods (all are joined to the gap's ends), of long gaps at -0.1-0.5.

And the blend factor for gaps of 41 frames or more apart from the shorter (``BLEND_WITHIN`` is
per crowd bin, 2 where fewer than 10 % of the other markers are missing; on 85_02, PCA alone
and the rigid fill alone beat the blend on 80- to 200-frame gaps on 5 markers and on l3). Per
crowd bin for long gaps (a variant not kept), first set l3, g200, g300, rec; short set l3, rec:
(1, inf, 2) 1.054, 1.397, 0.938, 3.043; 0.927, 3.140 (14 / 14 peers ahead); (1.5, inf, 2) 0.914,
1.360, 0.862, 3.040; 0.811, 3.138 (8 / 10); (3, inf, 2) 0.803, 1.338, 0.791, 3.038; 0.785, 3.128
(9 / 9), against the shipped (2, inf, 2) 0.792, 1.348, 0.801, 3.037; 0.801, 3.127 (7 / 10 of
131 / 100): the best method alone loses on validation, a wider blend gains 0.4 % on the mean
ratio (noise), so the factor stays one per crowd bin.

Then PCA's predictability (``fill.pca.PCAFill._held_out``, ``fill.auto.PREDICTABILITY_SCALE``).
Where few markers are missing PCA alone often beats the blend on long gaps (first set: 02_01,
13_11, 85_12 g300; 02_01 g300: PCA 0.47 / 0.62 cm against 0.69 / 0.74), its σ on the take
(1.1-1.9 cm) coming from its kind's and from copies on other markers, which it fills worse. PCA
fills frame by frame, so how well the gap's donors predict its marker at the frames it is seen,
held out, asks what the fill asks, and needs no room for a copy: on the long gaps (41 frames or
more) of the first set's l3, l30, g200 and g300 (2 seeds, 505 gaps), learned on the frames before
the gap's middle and predicted after it and the other way round, its log correlates 0.89 with
that of PCA's error on the gap (median ratio 1.20; l30 0.92, l3 0.88, g200 0.75, g300 0.57). It is
pooled with the kind's σ as the rigidity measure is (3 coordinates per frame it saw against
300). Measured (first set 2 seeds, short set 3, --blend-set), against the row before:

| variant | r20 | l3 | l30 | g200 | g300 | rec | short r20 | l3 | l30 | rec | blend r3 | r20 | r30 |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
| other-marker copies, share 0.1 (before) | 0.365 | 0.792 | 3.655 | 1.348 | 0.801 | 3.037 | 1.663 | 0.801 | 4.376 | 3.127 | 0.175 | 0.488 | 0.711 |
| halves, scale 1 | 0.354 | 0.676 | 3.400 | 1.339 | 0.889 | 3.006 | 1.663 | 0.801 | 4.376 | 3.122 | | | |
| halves, scale 1.25 | 0.353 | 0.683 | 3.401 | 1.349 | 0.943 | 3.010 | 1.663 | 0.801 | 4.376 | 3.121 | | | |
| 4 runs in time, scale 1 | 0.350 | 0.676 | 3.405 | 1.320 | 0.807 | 2.958 | 1.663 | 0.801 | 4.376 | 3.102 | 0.175 | 0.488 | 0.709 |
| 4 runs in time, scale 1.5 | 0.350 | 0.693 | 3.404 | 1.365 | 0.920 | 3.050 | | | | | | | |
| 4 runs in time, scale 0.75 (ships) | 0.350 | 0.657 | 3.418 | 1.326 | 0.741 | 2.948 | 1.663 | 0.801 | 4.376 | 3.102 | | | |

Peers ahead 15 / 17 / 6 before; 13 / 17 / 6 with the 4 runs at scale 1, 15 with 1.5, 11 / 17
with 0.75 (first set / short set). "Halves" (learned on one side of the gap's
middle, predicted on the other) asks the PCA to extrapolate across the take, which the gap fill,
learned on both sides, does not: it overrated PCA's error on 300-frame gaps where PCA was right
(HDM_bd g300: 0.73 against PCA's 0.51). The shipped measure cuts the training frames into 4 runs
in time, each predicted from the other 3 (``HELD_OUT_BLOCKS``): on the same 510 gaps its log
correlates 0.90 with that of PCA's error (l30 0.91, l3 0.90, g200 0.86, g300 0.75), median ratio
of error to measure 1.57. Mean ratio to the row before over the 13 case means: 0.977 (the
halves' rows were a variant not kept) for scale 1; 0.75 against 1 on the first set: 0.983 (g300
0.807 -> 0.741, l3 0.676 -> 0.657, l30 3.405 -> 3.418), which ships. The measure's median ratio
(1.57) would suggest a larger scale; the blend, pooling it by frames seen, prefers a smaller one
(0.5 not measured). Its --blend-set figures are of scale 1.
The short set's long gaps have too few frames around them for a measure (under 30 to learn
from), so it is unchanged there but for rec.
On the test take 85_02, after each choice (benchmarks/default_fill.py, scripts/results), before ->
scale 1 -> scale 0.75 (ships): l3 1.59 -> 1.65 -> 1.76 cm (± 0.67 over 3 seeds; issue 7's target of
1.6 now missed; the rigid fill 1.40), l30 10.43 -> 10.28 -> 10.56, rec 9.12 -> 8.59 -> 8.59, r20 0.64
-> 0.63 -> 0.63; Table 2 at 20 / 30 % 0.99 / 1.41 -> 0.96 / 1.39 -> 0.97 / 1.39; gap duration 80
frames 0.78 -> 0.61 -> 0.62, 300 1.83 -> 1.67 -> 1.84; long gaps 3 markers 1.82 -> 1.91 -> 2.08, 30
markers 17.06 -> 16.53 -> 17.03. The test take prefers less weight on PCA where the validation takes
prefer more; reported, not undone (that would be choosing on the test take). The ballet take (30
fps, 100 frames) is unchanged: no measure in so short a take.

Then the long set (``--long-set``, added after the PCA measure shipped, to see on validation
what the test take 85_02 showed: 3-marker long gaps and 5-marker 100-200-frame gaps in an
810-frame take, where the rigid fill or PCA alone beat the blend). It showed more than
85_02: on 135_02@0 g200 (seed 1) the blend erred by 3.8 cm where PCA alone erred by 0.9,
nearly all of it on one wrist gap (LWRB, 200 frames): PCA 1.8 cm off with σ 0.35 on that gap
(its own copies, 600 coordinates), the Kalman and pattern fills 9.5 and 8.4 cm off together,
and the straying check raised PCA's σ to 7.9 cm, handing the gap to the two that shared a
failure (blend 8.5 cm). Variants (2 seeds; first set l3, g200, g300 and long set; "before" is
the shipped row of the table above):

| variant | first l3 | g200 | g300 | peers ahead | long l3 | g100 | g200 | peers ahead |
|---|---|---|---|---|---|---|---|---|
| PCA's measure, scale 0.75 (before) | 0.657 | 1.326 | 0.741 | 4 of 96 | 1.653 | 0.796 | 1.276 | 10 of 105 |
| PCA's measure not used | | | | | 1.743 | 0.808 | 1.283 | 11 |
| PCA's measure, scale 0.5 | | | | | 1.746 | 0.803 | 1.277 | 11 |
| PCA's measure, scale 1 | | | | | 1.588 | 0.740 | 1.277 | 9 |
| no straying check | 0.820 | 1.496 | 0.741 | 6 | 1.717 | 0.755 | 1.019 | 9 |
| straying only from others that agree | 0.820 | 1.326 | 0.741 | 5 | 1.653 | 0.713 | 0.984 | 8 |
| straying unless the gap's own copies back it | 0.657 | 1.326 | 0.741 | 4 | 1.653 | 0.755 | 1.019 | 9 |
| + PCA's measure x share^0.17 | 0.657 | 1.326 | 0.739 | 4 | 1.605 | 0.771 | 1.004 | 9 |
| + measures x share^(0.62, 0.45) (ships) | 0.627 | 1.314 | 0.717 | 3 | 1.660 | 0.771 | 0.946 | 7 |

"Others that agree" (a variant not kept): a method is raised only if two of those it strays
from are within the check's distance of each other; it lost 13_11's l3 (seed 1: PCA 8.7 cm off
with σ 1.6, the network right at 2.2 and the rigid fill 13 cm off, the two at odds) where
raising PCA had helped. "Unless the gap's own copies back it": a method whose σ on the gap rests
on the gap's own copies at least as much as on its kind's (``GAP_PRIOR`` coordinates or more) is
not raised; the check was made for a kind's σ that a marker's gap defies, and such a σ is that
marker's at that length. Its other cases against before: first set r20 0.350 =, l30 3.418 =,
rec 2.948 -> 2.943 (8 of 105 peers ahead against 7); short set r20 1.663 -> 1.668, l3 0.801 =,
l30 4.376 =, rec 3.102 -> 3.072 (18 of 200 against 17).

The share^β: the measures see the frames around a gap, not the gap, and
benchmarks/measure_calibration.py (PCA and the rigid fill alone on these takes' long gaps)
finds both fills' error against their measure growing with the gap's length against the frames
its marker is seen: log(error / measure) = c + β log(length / seen), β 0.62 for PCA and 0.45 for
the rigid fill where few markers are missing (430 and 394 gaps; on their own the first set's
0.63 / 0.40, the long set's 0.48 / 0.44). The fitted β multiply the measures (``MEASURE_SLOPES``;
their scales stay); "PCA's measure x share^0.17" applied only the difference of the two β. With
both, the other cases: first set r20 0.351, l30 3.414, rec 2.935 (8 of 105); short set r20 1.669,
l3 0.786, l30 4.372, rec 3.059 (18 of 200). Mean ratio to before over the 13 case means of the
three sets: 0.980 (the copies' backing alone), 0.969 (with both β), which ships. Not rerun on
--blend-set: its gaps are under 41 frames, where neither the check nor the measures apply.
PCA's scale again, with the β (all three sets; against the shipped 0.75):

| scale | r20 | l3 | l30 | g200 | g300 | rec | short r20 | l3 | l30 | rec | long l3 | g100 | g200 |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
| 0.75 (ships) | 0.351 | 0.627 | 3.414 | 1.314 | 0.717 | 2.935 | 1.669 | 0.786 | 4.372 | 3.059 | 1.660 | 0.771 | 0.946 |
| 1 | 0.350 | 0.642 | 3.416 | 1.311 | 0.725 | 2.937 | 1.669 | 0.786 | 4.372 | 3.044 | 1.552 | 0.767 | 0.959 |
| 1.25 | 0.350 | 0.654 | 3.435 | 1.376 | 0.779 | 2.943 | 1.669 | 0.786 | 4.372 | 3.045 | 1.476 | 0.762 | 0.993 |

Peers ahead 11 / 18 / 7 (first / short / long set), 12 / 17 / 7, 14 / 17 / 7. Mean ratio to 0.75
over the 13 case means: 0.998 (1), 1.008 (1.25): the long set's l3 prefers a larger scale (less
weight on PCA over 5 s gaps; 1.66 -> 1.48) and the first set's l3 and g300 a smaller one; a 0.2 %
gain is noise by the rule used for the blend factor above, so 0.75 stays. The rigid scale
likewise (its β raised the rigidity measure on 5 s gaps by about 1.6): 0.75: first set r20 0.351,
l3 0.673, l30 3.430, g200 1.312, g300 0.724, rec 2.938 (11 peers ahead); short set 1.672, 0.797,
4.376, 3.049 (20); long set l3 1.554, g100 0.769, g200 0.948 (7); 0.6: 0.351, 0.856, 3.513, 1.323,
0.743, 2.943 (15); 1.676, 0.799, 4.378, 3.048 (19); 1.486, 0.767, 0.956 (6). Mean ratio to 1 (ships)
1.003 and 1.028: the same trade as PCA's scale (the long set's l3 against the first set's), so 1
stays.
Also dropped (a variant not kept): PCA's measure grown by how novel the gap's donor poses are
instead of by the share, the donors' Hotelling T² over the gap against its mean over the
training frames, to the power 0.46. On the same 430 few-marker gaps it explains PCA's error
against its measure better than the share does (log correlation 0.78 against 0.54; residual s.d.
0.78 against 1.04; slope 0.46 on the first set, 0.41 on the long set; a diagnostic script, not
kept), but the blend loses with it: PCA's scale 0.2 / 0.3 (about where 0.75 sits against the
share fit's level: the T² fit's intercept is 1.3 lower in log): first set r20 0.356 / 0.353, l3 0.710 / 0.641, l30 3.628 / 3.575, g200 1.343 / 1.312,
g300 0.731 / 0.747, rec 3.052 / 3.032 (11 / 11 peers ahead); short set rec 3.069 / 3.068, the
rest as shipped; long set l3 1.924 / 1.765, g100 0.735 / 0.722, g200 0.980 / 1.086 (9 / 8). On
135_02@1400's l3 the rigid fill is right (1.06) and the blend with it 2.85 / 2.52 (shipped 1.86):
what decides is PCA's error against the rigid fill's, and a better measure of one alone moves
the balance where the other errs too. Nor the Kalman smoother's own posterior σ of a gap as its
measure: its log correlates 0.7-0.8 with the Kalman fill's error within a set of takes, but its
ratio to the error is 0.7 on the first set's l30 and 8 on the 30 Hz short set's (log correlation 0.39
over both; a diagnostic, not kept).

What each step fixed. The earlier probes misled on HDM_dg l30 (an 82-frame gap on 30 markers
in a 202-frame take): their copies, on other markers at times overlapping the real gap, left
almost no marker seen and rated the Kalman fill at 14.6 cm, against 1.5 cm on validation and
1.4 cm actual; and on the r20 gaps of 02_01 they doubled the share of markers missing, so most
copies fell in the 30 %-or-more crowd bin and the real gaps' bin kept its validation σ (rigid
0.41 cm for 16-40-frame gaps, actual 0.83). Counting a copy for its own kind misleads too: its
marker is missing for longer, so it is seen in less of the take and falls in another seen bin.
Copies only on the gaps' own markers leave a long gap in a short take with no copy, so its σ
stay the validation takes': g300 1.54 against 0.93; on 85_02 the gap-duration protocol of
scripts/results showed it first (300-frame gaps 7.96 cm against 2.85: the Kalman fill's
validation σ for those gaps is 1.7 cm, its errors there 7-60 cm); the fallback to another
marker is what validation (g300 here) then chose. Pooling the rigidity measure: in a short take
it sees only the frames either side of a long gap, little of the motion, and rated the donors
of HDM_dg's 30-marker occlusion (202 frames) at 1-5 mm where the rigid fill erred by 3 cm; over
120 frames it now counts as 360 coordinates against the kind's 300, in an 810-frame take as
about 2000. Weighing copies on other markers by half: they ask whether a method fills another
marker (often one as hard as a hand) with the gap's frames missing, and one such copy of 82
frames had moved Kalman's σ on HDM_dg from 1.5 to 13 cm (its real error there 1.5). The peers
still ahead are mostly long gaps in these short takes (l30: Kalman; g200/g300: PCA, or rigid on
the part it fills) and a few short-gap cases within 0.01-0.2 cm.

Tried and dropped (each measured with a variant of this script, not kept; before copies
counted for their source gap's kind): copying a long gap without room onto the neighbouring
marker steadiest in distance to it, at its own frames, one copy per occlusion: l3 1.050, l30
3.500; weighing each copy by how close its crowd is to the real gap's (within 0.1: no change);
an extra probe per long occlusion on the longest window where all its markers are seen
(HDM_dg l30 back to 5.8 cm: the per-take models then learn from too little of a short take);
scaling a method's σ on every kind of gap by its error ratio, take over validation, on the
kinds probed (r20 0.397 against 0.399, the rest unchanged); 4 probes instead of 2 (r20 0.381
against 0.399, the rest unchanged, for 5 fills of the take by every method instead of 3); a
prior of 100 or 1000 samples instead of 300 (r20 0.398 / 0.406). On choose_blend.py's short-gap
takes and seeds (what ``--blend-set`` runs; measured then, with factors (2, inf, 2)) copying half
the gaps lost on sparse gaps: r3 0.205 against 0.194 with all. Also dropped (variants
of this script, cases l3 l30 g200 g300, 131 paired comparisons): at most 1 or 3 copies on other
markers at any frame instead of all (l3 0.813 / 0.910, l30 4.13 / 3.99, g300 0.965 / 0.938; 15 /
18 peers ahead against 12; with the rigidity pooled, 1 at once: l3 0.847, l30 3.98, g300 0.824,
15); the copies of each gap updating that gap's own σ too (prior 300 to 10000 coordinates:
r20 0.396-0.399, g300 1.176 to 0.858 against 0.900; with the rigidity pooled, 10000: g300 0.919
against 0.859); copies on other markers weighted 0.25 or 0.1 instead of 0.5 (l3 0.785 / 0.786,
l30 3.68 / 3.61, g300 0.875 / 0.901; 13 / 14 peers ahead against 12).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from choose_blend import mask_for  # noqa: E402  (r3, rec and the evaluation cases)

from mocapfill import read_motion  # noqa: E402
from mocapfill.corruption import apply_mask  # noqa: E402
from mocapfill.evaluation.protocols import gap_duration  # noqa: E402
from mocapfill.fill import get_method  # noqa: E402
from mocapfill.fill.auto import AutoFill, gap_kind, shipped_model_path  # noqa: E402
from mocapfill.gaps import runs  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402
from mocapfill.synth.corpus import render_corpus  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
CASES = ("r20", "l3", "l30", "g200", "g300")
PEERS = ("spline", "rigid", "kalman", "pca", "pattern")


class OtherMarkerProbes(AutoFill):
    """The earlier probes: the whole pattern moved to other markers and rolled in time, cut
    where it met real gaps, each cut run's errors counted for its own kind of gap in the
    probed take."""

    def probe_copies(self, motion):
        rng = np.random.default_rng(self.seed)
        missing = motion.missing
        cols = np.flatnonzero(motion.fillable)
        observed = ~missing & motion.fillable[None, :]
        out = []
        for _ in range(self.probes):
            pattern = np.zeros_like(missing)
            pattern[:, cols] = missing[:, rng.permutation(cols)]
            pattern = np.roll(pattern, int(rng.integers(0, max(1, motion.n_frames))), axis=0) & observed
            out.append([(int(p), a, b, int(p), a, b) for p in cols for a, b in runs(pattern[:, p])])
        return out

    @staticmethod
    def _copy_kind(real, corrupted, copy, source, rate):
        return gap_kind(corrupted, *copy, rate=rate)


class CopyKind(AutoFill):
    """Copies on the gaps' own markers, their errors counted for the copy's own kind of gap in
    the probed take instead of their source gap's."""

    @staticmethod
    def _copy_kind(real, corrupted, copy, source, rate):
        return gap_kind(corrupted, *copy, rate=rate)


PREVIOUS = dict(consensus_evidenced=False, measure_slopes={})  # what came after the PCA measure's scale
LATER = dict(consensus=None, gap_prior=None, other_marker_share=None, predictability=None, **PREVIOUS)
BEFORE = dict(rigidity_pooled=False, other_marker_weight=1.0, edge_probes=False, **LATER)  # before pooling the rigidity
VARIANTS = {
    "other markers (before)": lambda **kw: OtherMarkerProbes(**BEFORE, **kw),
    "own markers, copy's kind": lambda **kw: CopyKind(other_marker_from=None, **BEFORE, **kw),
    "own markers": lambda **kw: AutoFill(other_marker_from=None, **BEFORE, **kw),
    "own markers, else another": lambda **kw: AutoFill(**BEFORE, **kw),
    "own markers, share 0.5": lambda **kw: AutoFill(probe_share=0.5, other_marker_from=None, **BEFORE, **kw),
    "+ rigidity pooled": lambda **kw: AutoFill(other_marker_weight=1.0, edge_probes=False, **LATER, **kw),
    "+ other marker x 0.5": lambda **kw: AutoFill(edge_probes=False, **LATER, **kw),
    "+ rigid scale 0.75": lambda **kw: AutoFill(rigidity_scale=0.75, edge_probes=False, **LATER, **kw),
    "+ ends probed at the other end": lambda **kw: AutoFill(**LATER, **kw),
    "+ a straying method's σ raised": lambda **kw: AutoFill(gap_prior=None, other_marker_share=None, predictability=None,
                                                            **PREVIOUS, **kw),
    "+ each gap's own copies, prior 1000": lambda **kw: AutoFill(gap_prior=1000.0, other_marker_share=None,
                                                                 predictability=None, **PREVIOUS, **kw),
    "+ each gap's own copies, prior 300": lambda **kw: AutoFill(gap_prior=300.0, other_marker_share=None,
                                                                predictability=None, **PREVIOUS, **kw),
    "+ each gap's own copies, prior 100": lambda **kw: AutoFill(other_marker_share=None, predictability=None,
                                                                **PREVIOUS, **kw),
    "+ other-marker copies 0.5 of those seen": lambda **kw: AutoFill(other_marker_share=0.5, predictability=None,
                                                                     **PREVIOUS, **kw),
    "+ other-marker copies 0.25 of those seen": lambda **kw: AutoFill(other_marker_share=0.25, predictability=None,
                                                                      **PREVIOUS, **kw),
    "+ other-marker copies 0.1 of those seen": lambda **kw: AutoFill(predictability=None, **PREVIOUS, **kw),
    "+ PCA's predictability, scale 1": lambda **kw: AutoFill(predictability=1.0, **PREVIOUS, **kw),
    "+ PCA's predictability, scale 1.5": lambda **kw: AutoFill(predictability=1.5, **PREVIOUS, **kw),
    "+ PCA's predictability, scale 0.5": lambda **kw: AutoFill(predictability=0.5, **PREVIOUS, **kw),
    "+ PCA's predictability, scale 0.75": lambda **kw: AutoFill(**PREVIOUS, **kw),
    "no straying check": lambda **kw: AutoFill(consensus=None, measure_slopes={}, **kw),
    "+ straying unless the gap's own copies back it": lambda **kw: AutoFill(measure_slopes={}, **kw),
    "+ PCA's measure x share^0.17": lambda **kw: AutoFill(measure_slopes={"pca": 0.17}, **kw),
    "+ measures x share^(0.62, 0.45) (ships)": lambda **kw: AutoFill(**kw),
    "+ and PCA's scale 1": lambda **kw: AutoFill(predictability=1.0, **kw),
    "+ and PCA's scale 1.25": lambda **kw: AutoFill(predictability=1.25, **kw),
    "+ and the rigid scale 0.75": lambda **kw: AutoFill(rigidity_scale=0.75, **kw),
    "+ and the rigid scale 0.6": lambda **kw: AutoFill(rigidity_scale=0.6, **kw),
}


def blend_set_takes():
    """choose_blend.py's takes for the short-gap cases (its seeds are 10-13)."""
    yield "02_01", read_motion(DATA / "c3d/cmu41/02_01.c3d"), True
    yield "HDM_dg", read_motion(DATA / "c3d/hdm05/HDM_dg_06-03_03_120.c3d"), True
    yield "HDM_bd@600", read_motion(DATA / "c3d/hdm05/HDM_bd_01-02_01_120.c3d").frames(600, 1560), True


def short_takes():
    """100-frame crops of validation takes subsampled to 30 Hz, as short as the ballet take."""
    def at_30(take):
        return take.every(int(round(take.rate / 30.0)))

    yield "02_01@30Hz", at_30(read_motion(DATA / "c3d/cmu41/02_01.c3d")).frames(0, 85), False
    for rel, starts in (("c3d/hdm05/HDM_bd_01-02_01_120.c3d", (0, 300)), ("c3d/cmu41/85_12.c3d", (0, 300)),
                        ("c3d/cmu41/135_02.c3d", (0, 200))):
        take = at_30(read_motion(DATA / rel))
        for start in starts:
            yield f"{Path(rel).stem[:6]}@30Hz+{start}", take.frames(start, start + 100), False
    for name, take in render_corpus(DATA):
        if name in ("daz:13_11", "daz:14_04", "daz:14_37"):
            yield name.split(":")[1] + "@30Hz", at_30(take).frames(0, 100), False


def long_takes():
    """810-frame crops at 120 Hz of the two long CMU takes, as long as 85_02 (the network
    trained on them: filled without it; 85_12@1300 is the first set's)."""
    for rel, starts in (("c3d/cmu41/85_12.c3d", (0, 2500, 3600)), ("c3d/cmu41/135_02.c3d", (0, 1400, 2800, 4200))):
        take = read_motion(DATA / rel)
        for start in starts:
            yield f"{Path(rel).stem}@{start}", take.frames(start, start + 810), False


def takes():
    """(name, take, whether the network may fill it)."""
    yield "02_01", read_motion(DATA / "c3d/cmu41/02_01.c3d"), True
    yield "HDM_dg", read_motion(DATA / "c3d/hdm05/HDM_dg_06-03_03_120.c3d"), True
    yield "HDM_bd@600", read_motion(DATA / "c3d/hdm05/HDM_bd_01-02_01_120.c3d").frames(600, 1560), True
    yield "85_12@1300", read_motion(DATA / "c3d/cmu41/85_12.c3d").frames(1300, 2110), False
    for name, take in render_corpus(DATA):
        if name in ("daz:13_11", "daz:14_04", "daz:14_37"):
            yield name.split(":")[1], take.frames(0, 1200), True


def case_mask(take, case: str, seed: int) -> np.ndarray | None:
    """The samples a case cuts from the take: gN, 5 markers with one gap each of N frames (None
    where the take is too short); the others as choose_blend.mask_for."""
    if case.startswith("g"):
        trials = gap_duration(take, (seed,), (int(case[1:]),))
        return trials[0].mask if trials else None
    return mask_for(take, case, seed)


def rmse(est: np.ndarray, truth: np.ndarray, where: np.ndarray) -> float:
    return float(np.sqrt(np.mean((est[where] - truth[where]) ** 2))) / 10.0


def score(fills: dict, take, mask: np.ndarray, take_name: str, case: str, overall: dict, paired: dict) -> None:
    """Cut ``mask`` from ``take``, fill it with every variant (name -> motion -> FillResult)
    and every peer; record each variant's RMSE (cm) over ``mask`` in ``overall[variant][case]``
    and, per peer, the peer's and the variant's RMSE over the samples the peer filled in
    ``paired``."""
    truth = take.in_units("mm").positions
    gappy = take.with_positions(apply_mask(take.positions, mask))
    peers = {p: get_method(p, edges="fill").fit([gappy]).transform(gappy).motion.in_units("mm").positions for p in PEERS}
    for variant, fill in fills.items():
        record(variant, fill(gappy).motion.in_units("mm").positions, peers, truth, mask, take_name, case,
               overall, paired)


def record(variant: str, est: np.ndarray, peers: dict, truth: np.ndarray, mask: np.ndarray, take_name: str,
           case: str, overall: dict, paired: dict) -> None:
    """``variant``'s RMSE (cm) over ``mask`` into ``overall[variant][case]`` and, per peer (name
    -> estimate, mm), the peer's and the variant's over the samples the peer filled into ``paired``."""
    overall.setdefault(variant, {}).setdefault(case, []).append(rmse(est, truth, mask))
    for peer, peer_est in peers.items():
        done = mask & np.isfinite(peer_est).all(axis=2)
        if done.any():
            paired.setdefault((variant, take_name, case, peer), []).append(
                (rmse(peer_est, truth, done), rmse(est, truth, done)))


def report(title: str, cases, overall: dict, paired: dict) -> None:
    """Per variant: the mean RMSE per case, and the peers ahead of it (mean over seeds, on
    the samples each peer filled)."""
    width = max([26] + [len(v) + 1 for v in overall])
    print(f"\n{title:<{width}}" + "".join(f"{c:>8}" for c in cases) + "  peers ahead")
    for variant in overall:
        ahead = [(t, c, p, float(np.mean([x[1] for x in v])), float(np.mean([x[0] for x in v])))
                 for (vv, t, c, p), v in paired.items() if vv == variant]
        losses = [a for a in ahead if a[4] < a[3]]
        print(f"{variant:<{width}}" + "".join(f"{np.mean(overall[variant].get(c, [np.nan])):>8.3f}" for c in cases)
              + f"  {len(losses)} of {len(ahead)}")
        print("    " + ", ".join(f"{t} {c} {p} {mine:.2f} vs {theirs:.2f}" for t, c, p, mine, theirs in losses))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--cases", nargs="+", default=list(CASES), help="r3, r10-r30, l3, l30, rec, gN (N-frame gaps)")
    ap.add_argument("--blend-set", action="store_true",
                    help="choose_blend.py's short-gap takes, cases r3, r20, r30 and seeds 10-13 instead")
    ap.add_argument("--short-set", action="store_true",
                    help="100-frame crops at 30 Hz of the validation takes (as short as the ballet take)")
    ap.add_argument("--long-set", action="store_true",
                    help="810-frame crops of the long CMU takes, as long as 85_02, without the network")
    ap.add_argument("--variants", nargs="+", help="run only these (names as printed)")
    args = ap.parse_args()
    if args.variants:
        for name in [v for v in VARIANTS if v not in args.variants]:
            del VARIANTS[name]
    cases, seeds, take_list = tuple(args.cases), range(args.seeds), takes
    if args.blend_set:
        cases, seeds, take_list = ("r3", "r20", "r30"), range(10, 14), blend_set_takes
    if args.short_set:
        take_list = short_takes
    if args.long_set:
        take_list = long_takes
    model = load_model(shipped_model_path())
    overall: dict[str, dict[str, list[float]]] = {}
    paired: dict[tuple, list[tuple[float, float]]] = {}  # (variant, take, case, peer) -> [(peer, auto)]
    for take_name, take, with_network in take_list():
        for case in cases:
            for seed in seeds:
                mask = case_mask(take, case, seed)
                if mask is None:
                    continue
                fills = {v: (lambda m, make=make: make(model=model, use_network=with_network, edges="fill").transform(m))
                         for v, make in VARIANTS.items()}
                score(fills, take, mask, take_name, case, overall, paired)
        print(f"filled {take_name}", flush=True)
    report("probes", cases, overall, paired)
    return 0


if __name__ == "__main__":
    sys.exit(main())
