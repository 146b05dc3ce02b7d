"""`mocapfill bench` runs end to end at a small size and reports what it promises."""

import json

from mocapfill.cli.main import main
from mocapfill.evaluation.limits import (
    Product,
    fused_step_products,
    limit,
    lstm_products,
    lstm_training_products,
    matmul_gflops,
    network_flops_per_frame,
)
from mocapfill.evaluation.speed import bench_take, measure

SHARES = ("share_of_matmul_limit", "fill_share_of_matmul_limit", "network_pass_share_of_matmul_limit")


def _shares(record: dict) -> list[float]:
    return [v for k, v in record.items() if k in SHARES]


def test_bench_small(tmp_path, capsys, data):
    out = tmp_path / "bench.json"
    real = data / "c3d/real-gaps/PiG_Motion-FlatFoot-Full.c3d"  # small, with gaps in its markers
    assert main(["bench", "--frames", "600", "--long-minutes", "0.1", "--methods", "linear", "lstm online",
                 "--takes", str(real), "--json", str(out), "--batch-takes", "2", "--batch-frames", "300",
                 "--train-processes", "1", "2", "--train-steps", "2"]) == 0
    d = json.loads(out.read_text())
    [row] = d["real_takes"]
    assert row["take"] == real.name and row["seconds"] >= 0 and row["frames"] > 0 and 0 < row["missing"] < 1
    assert d["matmul_gflops"] > 1 and d["take"]["frames"] == 600
    for key in ("online_stream", "causal_stream"):
        assert d[key]["p99_ms"] > 0 and d[key]["filled"] > 0.9 and 0 < d[key]["rmse_cm"] < 10
    assert d["fill"]["linear"]["frames_per_s"] > 0 and d["fill"]["linear"]["peak_rss_mb"] > 0
    net = d["networks"]["lstm"]
    for key in ("online_fused_p50_ms", "online_fused_p99_ms", "online_plain_p99_ms", "flops_per_frame"):
        assert net[key] > 0
    assert net["long_take"]["frames"] == 720 and net["training"]["frames_per_s"] > 0
    shares = _shares(d["fill"]["lstm online"]) + _shares(net["long_take"]) + _shares(net["training"])
    assert len(shares) == 4 and all(0 < v <= 1 for v in shares)  # a limit is not beaten: by construction
    assert [(b["jobs"], b["takes"], b["failed"]) for b in d["batch"]] == [(1, 2, 0), (2, 2, 0)]
    assert all(b["takes_per_minute"] > 0 for b in d["batch"] + d["batch_real_takes"])
    one, two = net["training_processes"]  # every process takes every step asked for
    assert (one["processes"], one["steps_per_process"], two["processes"], two["steps_per_process"]) == (1, [2], 2, [2, 2])
    assert all(t["frames_per_s"] > 0 for t in net["training_processes"])
    assert "GFLOP/s" in capsys.readouterr().out


def test_bench_take_and_flops():
    from mocapfill import read_motion
    from mocapfill import sample_path
    from mocapfill.nn.config import NetworkConfig

    truth, take = bench_take(read_motion(sample_path()), 1234)
    assert take.n_frames == 1234 and not truth.missing.any()
    assert abs(take.missing.mean() - 0.2) < 0.01

    class M:
        config = NetworkConfig(model="lstm", width=512, depth=2)
        pose_dim = 123

    assert network_flops_per_frame(M) == 2 * 4 * 512 * (123 + 512) + 2 * 4 * 512 * 1024 + 2 * 512 * 123
    assert measure(lambda: 41).value == 41 and matmul_gflops(n=128, seconds=0.05) > 0
    # the products the limit is timed at do exactly the FLOPs the work is counted at
    f = network_flops_per_frame(M)
    for batch, steps, chunk in ((19, 377, 128), (1, 600, 128), (3, 64, None)):
        assert sum(p.flops for p in lstm_products(M, batch, steps, chunk)) == batch * steps * f
    assert sum(p.flops for p in fused_step_products(M, 10)) == 10 * f
    assert sum(p.flops for p in lstm_training_products(M, 32, 64)) == 32 * 64 * (3 * f - 2 * 4 * 512 * 123)


def test_the_limit_is_never_beaten_by_construction():
    """The limit is the faster of the products' best timings and the work's own rate: a work
    timed faster than its products says they can go that fast, and is the limit."""
    products = [Product(10, 20, 30, 4)]
    slow, fast = limit(products, [{(10, 20, 30): 1e-3}, {(10, 20, 30): 2e-3}], 8e-3), limit(products, [{(10, 20, 30): 1e-3}], 1e-3)
    assert slow.flops == 2 * 10 * 20 * 30 * 4 and abs(slow.share - 0.5) < 1e-12 and not slow.beaten
    assert fast.share == 1.0 and fast.beaten and fast.gflops == fast.work_gflops


def test_network_shares_are_at_most_one_on_a_tiny_run():
    """Every network row and the in-process training at the smallest settings: each share of
    the limit measured at its own shapes, in its own process, is in (0, 1] (a property of how
    the limit is measured, not a speed)."""
    from mocapfill.evaluation.bench import NETWORK_ROWS, Bench, BenchSettings, fill_row
    from mocapfill.evaluation.bench_networks import training_in_process

    b = Bench.prepare(BenchSettings(frames=300, methods=NETWORK_ROWS, train_steps=1))
    records = [fill_row(b, name) for name in NETWORK_ROWS] + [training_in_process(b)]
    for r in records:
        assert 0 < r["share_of_matmul_limit"] <= 1 and r["limit_gflops"] >= r["products_gflops"] > 0, r


def _hold(mb: int, seconds: float = 0.4) -> int:
    """Touch ``mb`` MB of fresh memory and keep it for a while (long enough to be sampled)."""
    import time

    import numpy as np

    block = np.ones(mb * 2**20 // 8)
    time.sleep(seconds)
    return int(block[-1])


def _hold_in_worker(mb: int) -> int:
    import multiprocessing as mp

    with mp.get_context("fork").Pool(1) as pool:
        return pool.apply(_hold, (mb,))


def test_memory_held_at_once_counts_a_workers_own_pages_once():
    """Memory a step's worker allocates counts in the tree's figure; the pages the worker shares
    with its parent (all it inherited) count once, where the upper bound adds both peaks."""
    import sys

    import pytest

    if not sys.platform.startswith("linux"):
        pytest.skip("the tree's memory is read from /proc")
    own = measure(lambda: _hold(150))
    assert own.peak_tree_mb > 150
    base = own.peak_tree_mb - 150  # the process without the block: what a worker inherits
    held = measure(lambda: _hold_in_worker(150))
    assert held.peak_tree_mb > 150 + 0.5 * base  # the parent's pages and the worker's block
    assert held.peak_tree_mb < held.peak_rss_mb - 0.5 * base  # the inherited pages once, not twice
