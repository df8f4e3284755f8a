"""`experiment start` options become the ExperimentCreate body: lists from comma text, budgets, the selection."""

from __future__ import annotations

import pytest
import typer
from learningflow.cli.experiment_view import spec_from_options
from learningflow.schemas import ExperimentCreate


def test_budgets_and_select_last_reach_the_spec():
    body = spec_from_options({"seeds": "2", "episodes": 2000, "budgets": "500, 1000", "select_last": 5})
    assert body == {"seeds": [0, 1], "total_episodes": 2000, "budgets": [500, 1000], "selection": {"last": 5}}
    spec = ExperimentCreate(**body)
    assert spec.budgets == [500, 1000, 2000] and spec.selection.last == 5  # the total is always a budget


def test_validation_episodes_alone_keep_the_experiments_k():
    """`--validation-episodes` without `--select-last` (or an API body with only `episodes`) changes the
    validation, not the rule: the experiments' K stays, where Selection's own default (1) would switch it off."""
    body = spec_from_options({"seeds": "2", "validation_episodes": 25})
    assert body == {"seeds": [0, 1], "selection": {"episodes": 25}}
    assert ExperimentCreate(**body).selection.model_dump(include={"last", "episodes"}) == {"last": 3, "episodes": 25}
    both = ExperimentCreate(**spec_from_options({"seeds": "2", "select_last": 5, "validation_episodes": 25}))
    assert (both.selection.last, both.selection.episodes) == (5, 25)
    with pytest.raises(ValueError, match="selection.episodes"):
        ExperimentCreate(**spec_from_options({"seeds": "2", "validation_episodes": 0}))


def test_left_out_options_take_the_experiment_defaults():
    spec = ExperimentCreate(**spec_from_options({"seeds": "3", "episodes": 1500}))
    assert spec.budgets == [500, 1000, 1500] and spec.selection.last == 3 and spec.reward_candidates == 2


def test_a_bad_budget_list_says_what_to_write():
    with pytest.raises(typer.BadParameter, match="give e.g. 500,1000,2000"):
        spec_from_options({"budgets": "500,lots"})


def test_the_environment_processes_of_every_run_are_fixed_in_the_spec(monkeypatch):
    """Given: as asked. Left out: this machine's cores when the spec is made (LEARNINGFLOW_N_ENVS overrides), so
    every run of the grid, on whichever worker, trains with the same number; `--local N` divides the cores."""
    from learningflow.cli.experiment import local_n_envs

    assert ExperimentCreate(**spec_from_options({"seeds": "2", "n_envs": 3})).n_envs == 3
    monkeypatch.setenv("LEARNINGFLOW_N_ENVS", "4")
    assert ExperimentCreate(**spec_from_options({"seeds": "2"})).n_envs == 4
    assert local_n_envs(2) == 2 and local_n_envs(3) == 1 and local_n_envs(8) == 1  # at least one each
    with pytest.raises(ValueError, match="greater than or equal to 1"):
        ExperimentCreate(n_envs=0)
