"""`rpr-flex` run as a user runs it: a process of its own, under the issue's 3 GB
address-space limit and a time limit, so a command that allocates or works before checking
fails its test instead of passing slowly (with the limit, a MemoryError becomes a traceback,
exit 1)."""
import resource
import subprocess
import sys

MEMORY = 3 << 30  # bytes of address space for one CLI process (numpy + matplotlib need ~1 GB)


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def rpr_flex(*args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          preexec_fn=_limit_memory)


def assert_refused(p, *fragments, preamble=0):
    """Exit 2, exactly one line on stderr (after `preamble` progress lines) holding every
    fragment, no traceback, no stdout."""
    lines = p.stderr.strip().splitlines()[preamble:]
    assert p.returncode == 2, p.stderr[-2000:]
    assert len(lines) == 1, p.stderr[-2000:]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert p.stdout == ""
