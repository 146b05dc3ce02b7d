"""One registry from method name to factory (``mocapfill.methods.REGISTRY``), read by the
command line, batches and evaluation alike: a name means the same fill everywhere."""

from __future__ import annotations

import argparse

import pytest

from mocapfill.cli import evaluate as evaluate_cli
from mocapfill.cli.main import build_parser
from mocapfill.methods import FILL_METHODS, REGISTRY, get_method
from mocapfill.tasks.settings import FillSettings


def _fill_method_choices() -> list[str]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    fill = sub.choices["fill"]
    return list(next(a for a in fill._actions if "--method" in a.option_strings).choices)


def test_fill_takes_exactly_the_registrys_method_names():
    assert _fill_method_choices() == list(FILL_METHODS)
    assert set(REGISTRY) - set(FILL_METHODS) == {"online"}  # asked for with --online


@pytest.mark.parametrize("name", [n for n, s in REGISTRY.items() if s.kind in ("default", "classical")])
def test_a_batch_builds_what_the_registry_builds(name):
    built = FillSettings(method=name).build()
    assert type(built) is type(get_method(name))
    if name != "auto":  # the default fill's batch settings name its shipped models; its type is the point
        assert built.get_params() == get_method(name).get_params()


def test_evaluation_takes_every_name_that_needs_no_model_file():
    usable = [n for n, s in REGISTRY.items() if not s.needs_model]
    contenders = evaluate_cli._contenders(argparse.Namespace(methods=usable, models=[], online=False))
    assert len(contenders) == len(usable)
    with pytest.raises(Exception, match="unknown method lstm"):
        evaluate_cli._contenders(argparse.Namespace(methods=["lstm"], models=[], online=False))


def test_the_online_default_through_the_registry_is_the_fill_online_one():
    assert type(get_method("online")) is type(FillSettings(method="auto", online=True).build())
