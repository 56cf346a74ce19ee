"""The main job shows the user's run, not library notes they cannot act on (issue 30)."""

from __future__ import annotations

from .test_train_cli import tiny, train


def test_a_training_run_prints_no_library_tips_or_deprecation_notes(zoo_cache, tmp_path):
    res = train(
        tmp_path / "run",
        *tiny(zoo_cache),
        "trainer.max_steps=12",  # more steps than the zoo's batches per epoch
        "trainer.log_every_n_steps=50",
        "logger=csv",
        fork=False,  # a fresh interpreter: what its imports print counts too
    )
    text = res.stdout + res.stderr
    for note in ("litlogger", "smaller than the logging interval", "is deprecated"):
        assert note not in text, note
    assert "run directory:" in res.stdout  # the run's own report is still there
