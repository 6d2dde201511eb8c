#!/usr/bin/env bash
# The README's test command: install the system tools the tests need (apt-get when root,
# otherwise print what to install), create the virtual environment, build the sdist and the
# wheel (from the sdist), install the wheel with its test
# extra, run pytest on it. `.ci/run` calls this same script.
#
#   bash scripts/test.sh [pytest args...]
#
# Environment: VENV (default .venv), CI=true makes a missing tool a test failure (never a skip).
set -euo pipefail
cd "$(dirname "$0")/.."

# --- system packages: Debian name -> a command it provides -----------------------------------
declare -A NEED=(
    [chromium]=chromium                       # browser tests of `gpcdrive app` (Playwright)
    [gcc]=cc                                  # host C compiler: C, FMU and host-float tests
    [gcc-arm-none-eabi]=arm-none-eabi-gcc     # Cortex-M4F cross build of the generated C
    # semihosting newlib of the multilib the Cortex-M4F build links (hard-float FPv4-SP)
    [libnewlib-arm-none-eabi]=/usr/lib/arm-none-eabi/newlib/thumb/v7e-m+fp/hard/librdimon.a
    [qemu-system-arm]=qemu-system-arm         # runs the Cortex-M4F harness (mps2-an386)
)
missing=()
for pkg in "${!NEED[@]}"; do
    probe=${NEED[$pkg]}
    if [[ $probe == /* ]]; then [[ -e $probe ]] || missing+=("$pkg")
    else command -v "$probe" >/dev/null 2>&1 || missing+=("$pkg"); fi
done
if ((${#missing[@]})); then
    if [[ $(id -u) == 0 ]] && command -v apt-get >/dev/null; then
        echo "scripts/test.sh: installing ${missing[*]}" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
            "${missing[@]}" >/dev/null
    else
        echo "scripts/test.sh: missing system packages: ${missing[*]}" >&2
        echo "  install them with: sudo apt-get install ${missing[*]}" >&2
        echo "  (without them the browser/ARM tests fail under CI=true)" >&2
    fi
fi

# --- virtual environment, project, tests ----------------------------------------------------
VENV=${VENV:-.venv}
[[ -x $VENV/bin/python ]] || python3 -m venv "$VENV"
. "$VENV/bin/activate"
python -m pip install -q --upgrade pip build
# build the sdist, then the wheel from the sdist (proves both), and test the installed wheel
rm -rf dist
python -m build -q --outdir dist . >/dev/null
wheel=$(ls dist/gpcdrive-*.whl)
python -m pip install -q --force-reinstall --no-deps "$wheel"
python -m pip install -q "$wheel[test]"
python -m pytest "$@"
