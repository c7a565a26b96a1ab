"""The interrupt path: a Ctrl-C that lands where Python cannot raise it is not lost."""

from __future__ import annotations

import subprocess
import sys
import textwrap

# A KeyboardInterrupt raised inside a weakref callback is "unraisable": by default Python
# prints "Exception ignored in ..." with a traceback and carries on as if no Ctrl-C came.
_SCRIPT = textwrap.dedent(
    """
    import sys, time, weakref
    from hybridnav.errors import interrupts, redeliver_lost_interrupts

    if sys.argv[1] == "hooked":
        redeliver_lost_interrupts()

    class Thing:
        pass

    def callback(_ref):
        raise KeyboardInterrupt

    with interrupts("nothing kept"):
        thing = Thing()
        ref = weakref.ref(thing, callback)
        del thing  # the callback runs here, and its KeyboardInterrupt cannot propagate
        time.sleep(2.0)
        print("carried on", flush=True)
    """
)


def _run(mode: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _SCRIPT, mode], capture_output=True, text=True, timeout=60
    )


def test_a_ctrl_c_in_a_finaliser_is_printed_and_lost_without_the_hook() -> None:
    proc = _run("plain")
    assert "Exception ignored" in proc.stderr
    assert "carried on" in proc.stdout
    assert proc.returncode == 0


def test_the_hook_delivers_it_again_as_one_line_and_exit_130() -> None:
    proc = _run("hooked")
    assert "Traceback" not in proc.stderr
    assert "Exception ignored" not in proc.stderr
    assert "carried on" not in proc.stdout
    assert proc.stderr.strip() == "hnav: interrupted: nothing kept"
    assert proc.returncode == 130
