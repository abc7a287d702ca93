"""Fuzzing the command line and the GIF writer.

``segswarm demo | bench | swarm-report`` with random values for their options
either runs (exit 0) or exits with status 2 and a message naming the option (or
the config field it sets); ``write_gif`` works or names its bad argument.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from segswarm.cli import main
from tests.fuzz_values import EXAMPLES, FUZZ, anything, pick, succeeds_or_names

pytest.importorskip("pygame")
pytest.importorskip("imageio")

# Each valid example runs a tiny episode (demo also renders and writes a GIF).
FUZZ_CLI = settings(FUZZ, max_examples=max(1, EXAMPLES // 4))

junk = st.one_of(st.text(max_size=4), st.sampled_from(["", "-1", "1.5", "1e3", "x"]))


def value(valid, *near):
    """Option text: valid (as likely as not), near the valid, or junk."""
    return pick(valid, valid, st.sampled_from(near), junk)


def ints(lo, hi):
    return st.integers(lo, hi).map(str)


def out_path(suffix):
    """A file in the test's directory (``{dir}`` is filled in), or a bad one."""
    return st.sampled_from(
        [f"{{dir}}/o{suffix}", "{dir}/o.mp4", "{dir}", "{dir}/o.GIF"]
    )


# option -> (text strategy, names a message may use for it)
COMMANDS = {
    "demo": {
        "--groups": (value(ints(1, 2), "0", "65"), ["n_groups"]),
        "--robots-per-group": (value(ints(2, 3), "1", "0"), ["robots_per_group"]),
        "--learners": (value(ints(0, 2), "-1", "99"), ["n_learners"]),
        "--learner-policy": (
            value(st.sampled_from(["goal", "random", "ddqn-5x1"]), "ddqn-9x9"),
            [],
        ),
        "--policy": (value(st.sampled_from(["fl-orca", "goal-orca"]), "boids"), []),
        "--steps": (value(ints(1, 3), "0"), []),
        "--every": (value(ints(1, 3), "0"), []),
        "--fps": (value(ints(1, 100), "0", "101"), []),
        "--seed": (value(ints(0, 2**40), "-3"), ["seed"]),
        "--out": (out_path(".gif"), []),
    },
    "bench": {
        "--sizes": (value(st.sampled_from(["1x2", "2x2,1x3"]), "0x5", "8x", ","), []),
        "--steps": (value(ints(1, 3), "0"), []),
        "--policy": (value(st.sampled_from(["fl-orca", "goal-orca"]), "boids"), []),
        "--json": (out_path(".json"), []),
    },
    "swarm-report": {
        "--robots": (value(st.sampled_from(["2", "2,3"]), "1", "0", "2,,3"), []),
        "--groups": (value(st.sampled_from(["1", "1,2"]), "0", "65"), []),
        "--seeds": (value(ints(1, 1), "0"), []),
        "--policies": (value(st.just("goal-orca"), "boids", ","), []),
        "--max-steps": (value(ints(1, 4), "0"), []),
        "--json": (out_path(".json"), []),
        "--markdown": (out_path(".md"), []),
    },
}
# Options whose default would make a valid run slow: always given.
REQUIRED = {
    "demo": ("--steps", "--groups", "--robots-per-group", "--out"),
    "bench": ("--sizes", "--steps"),
    "swarm-report": ("--robots", "--groups", "--seeds", "--max-steps", "--policies"),
}


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    options = COMMANDS[command]
    given_ = set(REQUIRED[command]) | set(
        draw(st.lists(st.sampled_from(sorted(options)), unique=True, max_size=4))
    )
    argv = [command]
    for opt in sorted(given_):
        argv += [opt, draw(options[opt][0])]
    return argv


def run(argv):
    """(exit status, stderr) of ``segswarm argv``."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(argv)
        except SystemExit as exc:
            status = exc.code
    return status, err.getvalue()


@FUZZ_CLI
@given(command_lines())
def test_cli_runs_or_names_the_option(argv):
    with tempfile.TemporaryDirectory() as tmp:
        argv = [a.replace("{dir}", tmp) for a in argv]
        status, err = run(argv)
        event(f"exit {status}")
        if status == 0:
            if argv[0] == "demo":
                assert os.path.getsize(argv[argv.index("--out") + 1]) > 0
            return
    assert status == 2, (argv, status, err)
    options = COMMANDS[argv[0]]
    names = [opt for opt in argv if opt in options]
    names += [n for opt in names for n in options[opt][1]]
    names += ["scripted_policy"] if "--policy" in argv or "--policies" in argv else []
    # Errors with the sizes of bench and swarm-report name the config field.
    names += ["n_groups", "robots_per_group"]
    assert any(n in err for n in names), (argv, err)


frames = pick(
    st.integers(1, 3).map(lambda k: [np.zeros((4, 4, 3), np.uint8)] * k),
    st.integers(1, 3).map(lambda k: [np.zeros((4, 4, 3), np.uint8)] * k),
    st.just([]),
    st.just([np.zeros((4, 4, 3), np.uint8), np.zeros((5, 4, 3), np.uint8)]),
    st.just([np.zeros((4, 4), np.uint8)]),
)
fps = pick(
    st.integers(1, 100),
    st.floats(0.01, 100),
    st.floats(-1, 200),
    st.floats(0, 0.02),
    anything,
)


@FUZZ
@given(frames=frames, fps=fps, name=st.sampled_from(["a.gif", "a.GIF", "a.mp4", "a"]))
def test_write_gif_writes_or_names_the_argument(frames, fps, name):
    from segswarm.render import write_gif

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, name)
        ok, _ = succeeds_or_names(
            lambda: write_gif(frames, path, fps=fps), ["frames", "fps", "path"]
        )
        assert os.path.exists(path) == ok
