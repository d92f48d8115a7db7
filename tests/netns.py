"""Run a command in a network namespace of its own that has only the loopback device, so it can send nothing to any
address but 127.0.0.1. Ray advertises and listens on the machine's interface address even when told 127.0.0.1;
inside such a namespace that address is loopback. The Ray tests, the executor benchmark and CI run this way:

    python tests/netns.py python -m pytest -q          # as root (CI), or where unprivileged user namespaces work
    python tests/netns.py python -m benchmarks.executor

Already inside one, the command simply runs. The Ray tests skip themselves outside one (`loopback_only`).
"""

from __future__ import annotations

import os
import socket
import sys

# Ray tells its usage-statistics server nothing (inside the namespace it could not anyway).
ENVIRONMENT = {"RAY_USAGE_STATS_ENABLED": "0"}
LOOPBACK_ONLY = "only the loopback device"


def loopback_only() -> bool:
    """This process's network namespace has no device but `lo` (read through netlink: /sys/class/net shows the
    namespace sysfs was mounted in, not this process's)."""
    return [name for _, name in socket.if_nameindex()] == ["lo"]


def command(argv: list[str]) -> list[str]:
    """`argv` inside a fresh network namespace whose loopback device is up; unprivileged, mapped to root in a user
    namespace of its own."""
    unshare = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--net", "--map-root-user"]
    return [*unshare, "--", "sh", "-c", 'ip link set lo up && exec "$@"', "netns", *argv]


def main(argv: list[str]) -> None:
    if not argv:
        sys.exit(f"usage: python {sys.argv[0]} COMMAND [ARGS...]: runs COMMAND with {LOOPBACK_ONLY}")
    os.environ.update(ENVIRONMENT)
    run = argv if loopback_only() else command(argv)
    os.execvp(run[0], run)


if __name__ == "__main__":
    main(sys.argv[1:])
