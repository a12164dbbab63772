#!/usr/bin/env bash
# The whole test suite, from a fresh checkout: sets itself up, then runs pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$root/scripts/bootstrap.sh"
cd "$root"
# Every rclpy process started by the tests stays on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec "$root/.venv/bin/python" -m pytest test -q -p no:cacheprovider "$@"
