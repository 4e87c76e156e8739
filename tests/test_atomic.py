"""Atomic writes keep the old file and leave no temporary file behind on an error or an interrupt;
the CLI turns SIGTERM into an interrupt so that this cleanup runs. A read-back check runs before the
rename; plots go the same way."""

import os
import signal

import pytest

from sbmb import cli
from sbmb.atomic import write_text_atomic


def test_an_interrupted_write_keeps_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "gains.json"
    write_text_atomic(str(path), "old\n")

    def interrupted(src, dst):  # SIGTERM (turned into KeyboardInterrupt) just before the rename
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_text_atomic(str(path), "new\n")
    assert os.listdir(tmp_path) == ["gains.json"] and path.read_text() == "old\n"


def test_the_cli_turns_sigterm_into_an_interrupt(tmp_path, capsys):
    previous = signal.getsignal(signal.SIGTERM)
    try:
        assert cli.main(["faults", "--list"]) == 0
        with pytest.raises(KeyboardInterrupt):
            signal.getsignal(signal.SIGTERM)(signal.SIGTERM, None)
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_failed_read_back_check_keeps_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "bike.toml"
    write_text_atomic(str(path), "old\n")
    seen = []

    def check(tmp):
        seen.append(open(tmp).read())
        raise ValueError("round trip differs")

    with pytest.raises(ValueError, match="round trip differs"):
        write_text_atomic(str(path), "new\n", check=check)
    assert seen == ["new\n"]  # the check read the new text from the temporary file
    assert os.listdir(tmp_path) == ["bike.toml"] and path.read_text() == "old\n"


def test_a_plot_is_written_whole_and_its_figure_closed(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sbmb.plots import save_png

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    save_png(fig, str(tmp_path / "a.png"))
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not plt.fignum_exists(fig.number)
    fig, ax = plt.subplots()
    monkeypatch.setattr(os, "replace", lambda src, dst: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(OSError, match="disk full"):
        save_png(fig, str(tmp_path / "a.png"))
    assert os.listdir(tmp_path) == ["a.png"] and not plt.fignum_exists(fig.number)
