"""The command line ends without the interpreter's teardown once a command has succeeded
(cli/main.py, _exit_now): its output is complete, atexit handlers still run, a thread still
alive is waited for, and the exit status is the command's."""

import json
import subprocess
import sys

_RUN = """
import atexit, sys, threading
from brdfviz_cli.main import cli
atexit.register(lambda: print("atexit ran"))
class Torn:
    def __del__(self):
        print("torn down")
kept = Torn()               # the interpreter's teardown would delete it
if sys.argv[1] == "thread":     # alive until the main thread ends, however long the command
    threading.Thread(target=lambda: (threading.main_thread().join(),
                                     print("thread done"))).start()
sys.argv = ["brdfviz", *sys.argv[2:]]
cli()
"""


def _run(mode, *args):
    return subprocess.run([sys.executable, "-c", _RUN, mode, *args], capture_output=True,
                          text=True, timeout=120)


def test_output_is_complete_and_atexit_handlers_run():
    done = _run("plain", "models", "--json")
    assert done.returncode == 0, done.stderr
    text, last = done.stdout.rsplit("\n", 2)[0], done.stdout.splitlines()[-1]
    assert last == "atexit ran"             # and no "torn down": the teardown was skipped
    assert {m["name"] for m in json.loads(text)["models"]} >= {"lambert", "cook-torrance"}


def test_a_live_thread_is_waited_for():
    done = _run("thread", "models")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[-3:] == ["thread done", "atexit ran", "torn down"]    # an ordinary exit
    assert lines[0].startswith("lambert")


def test_bad_input_keeps_its_status_and_one_line():
    done = _run("plain", "lobe", "phong", "--theta-i", "100", "--out", "x.png")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("brdfviz: error: ")
    assert done.stdout.splitlines() == ["atexit ran", "torn down"]
