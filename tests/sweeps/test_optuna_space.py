"""The Optuna sweeper's search-space parsing (Hydra sweep syntax -> optuna distributions)."""

from __future__ import annotations

import optuna.distributions as D
import pytest

from nmb_lightning.sweeps.optuna import StudyDriver, SweepConfigError, search_space, split_arguments


def test_hydra_sweep_syntax_maps_to_distributions():
    space = search_space(
        {
            "model.optimizer.lr": "tag(log, interval(1e-5, 1e-3))",
            "model.net.layers": "choice(1, 2, 4)",
            "model.net.d": "range(32, 129, 32)",
            "model.lambda_rot": "interval(0.5, 2.0)",
            "data.batch_size": "tag(int, interval(4, 16))",
            "model.net.modulation": ["inside", "after"],
            "model": {"net": {"heads": "choice(2, 4)"}},  # nested keys flatten to dotted names
        }
    )
    assert space["model.optimizer.lr"] == D.FloatDistribution(1e-5, 1e-3, log=True)
    assert space["model.net.layers"] == D.CategoricalDistribution([1, 2, 4])
    assert space["model.net.d"] == D.CategoricalDistribution([32, 64, 96, 128])
    assert space["model.lambda_rot"] == D.FloatDistribution(0.5, 2.0)
    assert space["data.batch_size"] == D.IntDistribution(4, 16)
    assert space["model.net.modulation"] == D.CategoricalDistribution(["inside", "after"])
    assert space["model.net.heads"] == D.CategoricalDistribution([2, 4])


def test_command_line_sweeps_join_the_space_and_the_rest_stays_fixed():
    fixed, space = split_arguments(
        ["trainer.max_steps=10", "model.net.d=choice(32,64)", "+ablation=wo_rot"]
    )
    assert fixed == ["trainer.max_steps=10", "+ablation=wo_rot"]
    assert space == {"model.net.d": D.CategoricalDistribution([32, 64])}


@pytest.mark.parametrize("bad", ["0.1", "interval(1e-3", "glob(*)"])
def test_a_parameter_that_is_not_a_sweep_is_a_clear_error(bad):
    with pytest.raises(SweepConfigError, match="model.optimizer.lr"):
        search_space({"model.optimizer.lr": bad})


def test_bad_study_options_are_rejected():
    with pytest.raises(SweepConfigError, match="direction"):
        StudyDriver("s", None, "lower", "val/loss", 3, 1, None, None, {}, None, "val/loss")
    with pytest.raises(SweepConfigError, match="n_trials"):
        StudyDriver("s", None, "minimize", "val/loss", 0, 1, None, None, {}, None, "val/loss")


def test_a_resumed_study_does_not_replay_the_first_runs_random_draws(tmp_path):
    """Same seed, same storage: without reseeding, trial 1 of the resumed run would repeat
    trial 0's parameters (TPE's start-up draws come from the seeded generator)."""
    from omegaconf import OmegaConf

    space = search_space({"x": "interval(0.0, 1.0)"})
    sampler = OmegaConf.create({"_target_": "optuna.samplers.TPESampler", "seed": 0})

    def driver() -> StudyDriver:
        return StudyDriver(
            "s",
            f"sqlite:///{tmp_path / 'db.sqlite'}",
            "minimize",
            "v",
            2,
            1,
            sampler,
            None,
            {},
            None,
            "v",
        )

    first = driver().open_study()
    t0 = first.ask(space)
    first.tell(t0, 1.0)
    resumed = driver().open_study()
    t1 = resumed.ask(space)
    assert t1.params["x"] != t0.params["x"]


def test_a_study_whose_trials_keep_failing_stops(tmp_path):
    """A cause that fails every job (e.g. a bad override) ends the study after max_failures
    failures in a row, instead of asking new trials forever; completed ones reset the count."""
    from types import SimpleNamespace

    from hydra.core.utils import JobStatus
    from optuna.trial import TrialState

    from nmb_lightning.sweeps.optuna import StudyFailing

    calls = []

    def launch(overrides, first):
        calls.append(len(overrides))
        ok = len(calls) == 1  # the first batch completes, every later one fails
        return [
            SimpleNamespace(
                status=JobStatus.COMPLETED if ok else JobStatus.FAILED,
                return_value={"v": 1.0} if ok else None,
            )
            for _ in overrides
        ]

    driver = StudyDriver(
        "s",
        f"sqlite:///{tmp_path / 'db.sqlite'}",
        "minimize",
        "v",
        20,
        2,
        None,
        None,
        {"x": "interval(0.0, 1.0)"},
        None,
        "v",
        max_failures=3,
    )
    with pytest.raises(StudyFailing, match="4 trials in a row failed"):
        driver.run([], launch, tmp_path)
    study = driver.open_study()
    states = [t.state for t in study.trials]
    assert states.count(TrialState.COMPLETE) == 2 and states.count(TrialState.FAIL) == 4
    assert calls == [2, 2, 2] and (tmp_path / "history.csv").exists()
