"""Hostile settings, models, checkpoints and blend files: each refused in one line that names the
option or file, exit 2, no traceback, and nothing written (issue #40)."""

from __future__ import annotations

import copy
import json
import os
import pickle

import numpy as np
import pytest
import torch

from mocapfill import read_motion, write_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.shipped import BLEND, shipped
from mocapfill.io.jsonfile import read_json
from mocapfill.nn.config import TABLE1, ConfigError, NetworkConfig
from mocapfill.nn.modelfile import load_model

#: A network and schedule small enough to train in about a second on one core.
TINY = ["--model", "lstm", "--width", "8", "--depth", "1", "--sequence-length", "16", "--max-batches", "2"]


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


@pytest.fixture(scope="module")
def takes(walk, tmp_path_factory):
    """Two short takes of a real walk (train, validation) and a copy of the second with gaps."""
    folder = tmp_path_factory.mktemp("takes")
    train, val, gappy = folder / "train.c3d", folder / "val.c3d", folder / "gappy.c3d"
    write_motion(walk.frames(0, 200), train)
    write_motion(walk.frames(200, 343), val)
    v = walk.frames(200, 343)
    mask = random_gaps(v.n_frames, v.n_points, 0.05, np.random.default_rng(0), eligible=~v.missing)
    write_motion(v.with_positions(apply_mask(v.positions, mask)), gappy)
    return train, val, gappy


def exit_code(argv) -> int:
    """``main``'s exit code, whether it returns it or argparse raises SystemExit with it."""
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


def refused(capsys, argv, *named, written=()) -> str:
    """Run the command line; assert exit 2, one line on stderr naming ``named``, no traceback
    nor internal error, and none of ``written`` there afterwards. The line, for more checks."""
    code = exit_code(argv)
    out, err = capsys.readouterr()
    assert code == 2, (argv, out, err)
    assert err.count("\n") == 1 and err.strip(), err
    assert "Traceback" not in err and "internal error" not in err and "weights_only" not in err, err
    for name in named:
        assert str(name) in err, (name, err)
    for path in written:
        assert not os.path.exists(path), path
    return err


def train_argv(takes, out, *extra):
    train, val, _ = takes
    return ["train", *TINY, "--train", train, "--val", val, "-o", out, *extra]


def ckpt_of(path) -> str:
    return f"{path}.ckpt"


# --- settings ----------------------------------------------------------------------------------

@pytest.mark.parametrize("option,value", [
    ("--epochs", "0"), ("--batch-size", "0"), ("--patience", "0"), ("--width", "-3"), ("--depth", "0"),
    ("--sequence-length", "0"), ("--dropout", "1"), ("--dropout", "-0.1"), ("--lr", "0"), ("--lr", "nan"),
    ("--noise", "-1"), ("--missing-rate", "1"), ("--gap-mean", "0"), ("--gap-sd", "-1"),
    ("--long-gap-markers", "0"), ("--long-gap-probability", "1.5"), ("--max-batches", "-1"), ("--seed", "-1"),
    ("--memory-frames", "0"), ("--device", "nonsense"),
])
def test_train_refuses_a_setting_out_of_range_before_anything_is_written(takes, tmp_path, capsys, option, value):
    out = tmp_path / "m.pt"
    argv = train_argv(takes, out, "--epochs", "1")  # a later --epochs wins
    refused(capsys, argv + [option, value], option, written=(out, ckpt_of(out)))


def test_an_explicit_zero_dropout_is_honoured_and_the_defaults_are_table1s(takes, tmp_path, capsys):
    out = tmp_path / "m.pt"
    assert main([str(a) for a in train_argv(takes, out, "--epochs", "1", "--dropout", "0")]) == 0
    assert load_model(out).config.dropout == 0.0
    for kind, table in TABLE1.items():
        config = NetworkConfig(model=kind)
        assert {k: getattr(config, k) for k in table} == table
        assert config.stride == table["sequence_length"] // 2


def test_every_network_setting_is_checked_in_one_place():
    for field, bad in [("epochs", 0), ("patience", 0), ("batch_size", 0), ("dropout", 1.0), ("seed", -1),
                       ("learning_rate", float("inf")), ("width", True), ("width", 2.5), ("stride", 0)]:
        with pytest.raises(ConfigError) as info:
            NetworkConfig(**{field: bad})
        assert info.value.name == field
    with pytest.raises(ConfigError):  # a model file's stored config is held to the same rules
        NetworkConfig.from_dict({**NetworkConfig().to_dict(), "epochs": 0})


def test_shipped_models_still_load(data):
    from mocapfill.shipped import LSTM, shipped

    assert load_model(shipped(LSTM)).config.width == 512


# --- checkpoints -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def checkpoint(takes, tmp_path_factory):
    """A real checkpoint and model of the tiny network after one epoch."""
    out = tmp_path_factory.mktemp("ckpt") / "base.pt"
    assert main([str(a) for a in train_argv(takes, out, "--epochs", "1")]) == 0
    return out


class _Crafted:
    def __reduce__(self):
        return (os.system, ("echo crafted",))


def _resume(takes, tmp_path, content: bytes, *extra):
    out = tmp_path / "r.pt"
    ckpt = tmp_path / "r.pt.ckpt"
    ckpt.write_bytes(content)
    return out, ckpt, train_argv(takes, out, "--epochs", "2", "--resume", *extra)


@pytest.mark.parametrize("damage", ["truncated", "empty", "crafted pickle", "not torch", "a model file",
                                    "no config", "weights of another shape", "history damaged"])
def test_resume_refuses_a_damaged_checkpoint(takes, checkpoint, tmp_path, capsys, damage):
    good = open(ckpt_of(checkpoint), "rb").read()
    if damage == "truncated":
        content = good[: len(good) // 2]
    elif damage == "empty":
        content = b""
    elif damage == "crafted pickle":
        content = pickle.dumps(_Crafted())
    elif damage == "not torch":
        content = b"epoch 1\n" * 100
    elif damage == "a model file":
        content = checkpoint.read_bytes()
    else:
        state = torch.load(ckpt_of(checkpoint), weights_only=True)
        if damage == "no config":
            del state["config"]
        elif damage == "weights of another shape":
            state["net"][next(iter(state["net"]))] = torch.zeros(2, 2)
        else:
            state["history"] = [{"nonsense": 1}]
        path = tmp_path / "tmp.ckpt"
        torch.save(state, path)
        content = path.read_bytes()
    out, ckpt, argv = _resume(takes, tmp_path, content)
    refused(capsys, argv, ckpt, written=(out,))
    assert ckpt.read_bytes() == content  # the checkpoint is left as it was


@pytest.mark.parametrize("extra,said", [(["--width", "16"], "width 8 against 16"),
                                        (["--model", "window"], "model 'lstm' against 'window'"),
                                        (["--missing-rate", "0.3"], "missing_rate 0.2 against 0.3")])
def test_resume_refuses_a_checkpoint_of_other_settings(takes, checkpoint, tmp_path, capsys, extra, said):
    out, ckpt, argv = _resume(takes, tmp_path, open(ckpt_of(checkpoint), "rb").read(), *extra)
    err = refused(capsys, argv, ckpt, "other settings", written=(out,))
    assert said in err


def test_resume_refuses_a_checkpoint_of_other_markers(walk, takes, checkpoint, tmp_path, capsys):
    fewer_train, fewer_val = tmp_path / "t.c3d", tmp_path / "v.c3d"
    write_motion(walk.frames(0, 200).select(list(range(40))), fewer_train)
    write_motion(walk.frames(200, 343).select(list(range(40))), fewer_val)
    out = tmp_path / "r.pt"
    (tmp_path / "r.pt.ckpt").write_bytes(open(ckpt_of(checkpoint), "rb").read())
    argv = ["train", *TINY, "--train", fewer_train, "--val", fewer_val, "-o", out, "--epochs", "2", "--resume"]
    refused(capsys, argv, "r.pt.ckpt", "other markers", written=(out,))


def test_resume_with_another_schedule_goes_on(takes, checkpoint, tmp_path, capsys):
    out, _, argv = _resume(takes, tmp_path, open(ckpt_of(checkpoint), "rb").read(), "--patience", "3")
    assert main([str(a) for a in argv]) == 0
    assert "resumed from" in capsys.readouterr().out and load_model(out).summary["epochs"] == 2


# --- model files -------------------------------------------------------------------------------

class _StorageOf:
    """Pickled as a storage of ``numel`` floats (what torch.save writes for a tensor's storage)."""
    def __init__(self, numel):
        self.numel = numel


class _Tensor:
    """Pickled as a tensor of ``size`` on a storage of ``numel`` floats."""
    def __init__(self, numel, size):
        self.numel, self.size = numel, size

    def __reduce__(self):
        from collections import OrderedDict
        return (torch._utils._rebuild_tensor_v2, (_StorageOf(self.numel), 0, self.size, (1,), False, OrderedDict()))


def _crafted_torch_file(path, obj, numel=4):
    """A torch.save-like zip archive of ``obj`` with one storage record of ``numel`` floats."""
    import io
    import zipfile

    class Pickler(pickle.Pickler):
        def persistent_id(self, o):
            return ("storage", torch.FloatStorage, "0", "cpu", o.numel) if isinstance(o, _StorageOf) else None

    buffer = io.BytesIO()
    Pickler(buffer, protocol=2).dump(obj)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("archive/data.pkl", buffer.getvalue())
        z.writestr("archive/byteorder", "little")
        z.writestr("archive/data/0", np.zeros(numel, np.float32).tobytes())


@pytest.mark.parametrize("damage", ["truncated", "crafted pickle", "a checkpoint", "a gap network",
                                    "stored settings out of range", "a folder", "crafted torch file",
                                    "tensor beyond its storage", "storage too short"])
@pytest.mark.parametrize("method", ["lstm", "auto", "bidir"])
def test_fill_refuses_a_model_file_of_the_wrong_kind_or_damaged(takes, checkpoint, tmp_path, capsys, damage,
                                                               method):
    from mocapfill.shipped import BIDIR, shipped

    path = tmp_path / "bad.pt"
    if damage == "truncated":
        path.write_bytes(checkpoint.read_bytes()[:1000])
    elif damage == "crafted pickle":
        path.write_bytes(pickle.dumps(_Crafted()))
    elif damage == "a checkpoint":
        path.write_bytes(open(ckpt_of(checkpoint), "rb").read())
    elif damage == "a gap network":
        path = shipped(BIDIR) if method != "bidir" else checkpoint  # bidir given the paper's network
    elif damage == "a folder":
        path = tmp_path
    elif damage == "crafted torch file":  # a zip archive as torch.save writes, whose pickle calls os.system
        torch.save(_Crafted(), path)
    elif damage == "tensor beyond its storage":
        _crafted_torch_file(path, {"format": "mocapfill-model", "w": _Tensor(4, (10 ** 6,))})
    elif damage == "storage too short":
        _crafted_torch_file(path, {"format": "mocapfill-model", "w": _Tensor(10 ** 6, (4,))}, numel=4)
    else:
        payload = torch.load(checkpoint, weights_only=True)
        payload["config"]["dropout"] = -1.0  # the sentinel the old config read as "Table 1's"
        torch.save(payload, path)
    out = tmp_path / "o.c3d"
    refused(capsys, ["fill", takes[2], "-o", out, "--method", method, "--model", path], path, written=(out,))


def test_the_torch_free_reader_reads_what_torch_reads(checkpoint, tmp_path):
    """nn.ptfile, what reads the model files: the shipped networks, a checkpoint, and tensors that
    are views of one storage (transposed, sliced, offset), of every dtype it takes, as torch.load
    reads them; what it refuses, refused by name."""
    from mocapfill.nn.ptfile import PtFileError, read_torch_file
    from mocapfill.shipped import BIDIR, LSTM

    def same(a, b, where="."):
        if isinstance(b, torch.Tensor):
            assert isinstance(a, np.ndarray) and a.dtype == b.numpy().dtype and a.shape == tuple(b.shape), where
            np.testing.assert_array_equal(a, b.numpy(), err_msg=where)
        elif isinstance(b, dict):
            assert list(a) == list(b), where
            for k in b:
                same(a[k], b[k], f"{where}/{k}")
        elif isinstance(b, (list, tuple)):
            assert type(a) is type(b) and len(a) == len(b), where
            for i, (x, y) in enumerate(zip(a, b)):
                same(x, y, f"{where}[{i}]")
        else:
            assert a == b or (a != a and b != b), (where, a, b)

    x = torch.arange(24, dtype=torch.float64).reshape(2, 3, 4)
    views = {"permuted": x.permute(2, 0, 1), "sliced": x[1, ::2, 1:], "empty": torch.zeros(0, 3),
             "scalar": torch.tensor(3.5), "int64": torch.arange(5), "bool": torch.tensor([True, False]),
             "half": torch.ones(3, dtype=torch.float16), "uint8": torch.arange(4, dtype=torch.uint8),
             "int8": torch.arange(4, dtype=torch.int8) - 2, "int32": torch.arange(3, dtype=torch.int32)}
    torch.save(views, tmp_path / "views.pt")
    for path in (shipped(LSTM), shipped(BIDIR), ckpt_of(checkpoint), tmp_path / "views.pt"):
        with open(path, "rb") as fh:
            same(read_torch_file(fh), torch.load(path, weights_only=True))
    torch.save({"w": torch.zeros(2, dtype=torch.bfloat16)}, tmp_path / "bf16.pt")
    with open(tmp_path / "bf16.pt", "rb") as fh, pytest.raises(PtFileError, match="BFloat16Storage"):
        read_torch_file(fh)


def test_evaluate_and_fit_blend_refuse_a_damaged_model_before_any_output(takes, tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x80\x04not a model")
    report = tmp_path / "report"
    refused(capsys, ["evaluate", "--protocol", "table2", "--takes", takes[1], "--methods", "linear",
                     "--models", bad, "-o", report, "-q"], bad, written=(report,))
    blend = tmp_path / "b.json"
    refused(capsys, ["fit-blend", takes[0], takes[1], "-o", blend, "--model", bad, "-q"], bad, written=(blend,))


# --- blend files -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def shipped_blend_dict():
    return json.loads(shipped(BLEND).read_text())


def _variant(good, change):
    d = copy.deepcopy(good)
    change(d)
    return json.dumps(d)


def _only(d, members):
    d["coefficients"] = {m: d["coefficients"].get(m, d["coefficients"]["pca"]) for m in members}
    d["variance"] = {m: 0.1 for m in members}


BAD_BLENDS = {
    "deeply nested": lambda good: "[" * 100_000,
    "a huge integer": lambda good: "1" * 10_000,
    "not JSON": lambda good: "{",
    "not an object": lambda good: "[1, 2]",
    "no member this version has": lambda good: _variant(good, lambda d: _only(d, ["foo", "bar"])),
    "card not an object": lambda good: _variant(good, lambda d: d.__setitem__("card", "x")),
    "card a number": lambda good: _variant(good, lambda d: d.__setitem__("card", 5)),
    "other kinds": lambda good: _variant(good, lambda d: d["kinds"].__setitem__("long_from", 40)),
    "no kinds": lambda good: _variant(good, lambda d: d.pop("kinds")),
    "features not a list": lambda good: _variant(good, lambda d: d.__setitem__("features", 5)),
    "huge sharpness": lambda good: _variant(good, lambda d: d.__setitem__("sharpness", 1e300)),
    "huge coefficients": lambda good: _variant(good, lambda d: d["coefficients"].__setitem__(
        "pca", [1e300] * len(d["coefficients"]["pca"]))),
    "infinite variance": lambda good: _variant(good, lambda d: d["variance"].__setitem__("pca", 1e999)),
}


@pytest.mark.parametrize("damage", list(BAD_BLENDS))
def test_fill_refuses_a_blend_file_it_cannot_use(takes, shipped_blend_dict, tmp_path, capsys, damage):
    blend = tmp_path / "b.json"
    blend.write_text(BAD_BLENDS[damage](shipped_blend_dict))
    out = tmp_path / "o.c3d"
    refused(capsys, ["fill", takes[2], "-o", out, "--blend", blend], blend, written=(out,))
    folder = tmp_path / "batch"  # a batch too: before its folder is made
    refused(capsys, ["fill", takes[2], takes[1], "-o", folder, "--blend", blend], blend, written=(folder,))


def test_a_networks_only_blend_with_no_network_is_refused(takes, shipped_blend_dict, tmp_path, capsys):
    blend = tmp_path / "b.json"
    blend.write_text(_variant(shipped_blend_dict, lambda d: _only(d, ["lstm", "bidir"])))
    out = tmp_path / "o.c3d"
    err = refused(capsys, ["fill", takes[2], "-o", out, "--blend", blend, "--no-network"], blend, written=(out,))
    assert "names no member this fill uses" in err


def test_a_member_this_version_lacks_is_left_out_with_a_note(takes, shipped_blend_dict, tmp_path, capsys):
    blend = tmp_path / "b.json"
    blend.write_text(_variant(shipped_blend_dict, lambda d: _only(d, ["spline", "pca", "later"])))
    out = tmp_path / "o.c3d"
    assert main(["fill", str(takes[2]), "-o", str(out), "--blend", str(blend), "--no-network"]) == 0
    printed = capsys.readouterr().out
    assert "left out later" in printed and "blend: " in printed
    assert read_motion(out).missing.sum() < read_motion(takes[2]).missing.sum()  # the known members filled


def test_read_json_bounds_the_file(tmp_path, monkeypatch):
    import mocapfill.io.jsonfile as jsonfile

    path = tmp_path / "big.json"
    path.write_text(json.dumps({"x": list(range(1000))}))
    monkeypatch.setattr(jsonfile, "MAX_JSON_BYTES", 100)
    with pytest.raises(ValueError, match="big.json: cannot read blend file .*at most 100"):
        read_json(path, "blend file")


def test_an_uncertainty_model_of_negative_factors_is_refused(tmp_path):
    from mocapfill.ensemble.uncertainty import UncertaintyModel
    from mocapfill.shipped import UNCERTAINTY, shipped

    d = json.loads(shipped(UNCERTAINTY).read_text())
    for change in ({"scale": {"auto": -1.0}}, {"profile": float("nan")}, {"card": 3}):
        path = tmp_path / "u.json"
        path.write_text(json.dumps({**d, **change}))
        with pytest.raises(ValueError, match="u.json"):
            UncertaintyModel.load(path)


# --- fit-blend ---------------------------------------------------------------------------------

@pytest.mark.parametrize("frames", [1, 2, 60])
def test_fit_blend_refuses_a_take_too_short_before_any_fill(walk, takes, tmp_path, capsys, frames):
    short = tmp_path / f"short{frames}.c3d"
    write_motion(walk.frames(0, frames), short)
    out = tmp_path / "b.json"
    err = refused(capsys, ["fit-blend", short, takes[0], "-o", out, "--no-network", "-q"], short, written=(out,))
    assert "too short" in err


# --- the other commands' options ---------------------------------------------------------------

@pytest.mark.parametrize("argv,option", [
    (["evaluate", "--protocol", "table2", "--takes", "{val}", "-o", "{tmp}/ev", "--seeds", "-1"], "--seeds"),
    (["evaluate", "--protocol", "generalization", "--takes", "{val}", "--train", "{train}", "--val", "{val}",
      "-o", "{tmp}/ev", "--epochs", "0"], "--epochs"),
    (["evaluate", "--protocol", "generalization", "--takes", "{val}", "--train", "{train}", "--val", "{val}",
      "-o", "{tmp}/ev", "--width", "0"], "--width"),
    (["evaluate", "--protocol", "generalization", "--takes", "{val}", "--train", "{train}", "--val", "{val}",
      "-o", "{tmp}/ev", "--max-batches", "-1"], "--max-batches"),
    (["synth", "render", "cmu41-asf", "--bvh", "x.bvh", "-o", "{tmp}/ev.c3d", "--seed", "-1"], "--seed"),
    (["synth", "fit", "--c3d", "{val}", "--bvh", "x.bvh", "-o", "{tmp}/ev.json", "--first", "0"], "--first"),
    (["synth", "fit", "--c3d", "{val}", "--bvh", "x.bvh", "-o", "{tmp}/ev.json", "--skip", "-5"], "--skip"),
    (["bench", "--frames", "0", "--json", "{tmp}/ev.json"], "--frames"),
    (["bench", "--batch-frames", "0", "--json", "{tmp}/ev.json"], "--batch-frames"),
    (["bench", "--train-processes", "0", "--json", "{tmp}/ev.json"], "--train-processes"),
    (["bench", "--jobs", "0", "--json", "{tmp}/ev.json"], "--jobs"),
    (["bench", "--long-minutes", "-1", "--json", "{tmp}/ev.json"], "--long-minutes"),
    (["demo", "--seed", "-1", "-o", "{tmp}/ev"], "--seed"),
    (["demo", "-o", "{val}"], "--output-dir"),
])
def test_counts_sizes_and_seeds_are_refused_in_one_line(takes, tmp_path, capsys, argv, option):
    train, val, _ = takes
    refused(capsys, [a.format(val=val, train=train, tmp=tmp_path) for a in argv], option)
    assert not any(p.name.startswith("ev") for p in tmp_path.iterdir())
