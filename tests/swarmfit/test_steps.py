"""swarmfit.cli.steps: a demo's commands run in-process; one stopped by Ctrl-C, SIGTERM or SIGHUP stops
the demo with the same exit code (issue 24, item 5), not an internal error."""
import contextlib
import io
import signal

import pytest

from swarmfit.cli.run import run_cli
from swarmfit.cli.steps import StepFailed, StepLog


def _stopped_command(sig):
    def main(argv):
        def body():
            signal.raise_signal(sig)
            for _ in range(1000):
                pass
        return run_cli(body, "tool")
    return main


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)])
def test_a_stopped_step_stops_the_demo_with_its_exit_code(tmp_path, sig, code):
    log = StepLog(tmp_path, "tool", stream=None)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        got = run_cli(lambda: log.run(_stopped_command(sig), ["fit", "x.csv"], "fit"), "tool")
    first = "tool: interrupted" if sig == signal.SIGINT else f"tool: terminated by {signal.Signals(sig).name}"
    assert got == code
    assert err.getvalue() == f"{first}\ntool: interrupted during demo step 'tool fit x.csv' (what it saved is above)\n"


def test_a_failed_step_is_still_a_step_failure(tmp_path):
    log = StepLog(tmp_path, "tool", stream=None)
    with pytest.raises(StepFailed, match="failed with exit code 2"):
        log.run(lambda argv: 2, ["fit"], "fit")
