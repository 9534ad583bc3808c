#!/usr/bin/env bash
# make test-pythons: the test suite on every supported interpreter this machine has.
#
# For each minor version from pyproject's requires-python up to 3.13 it looks for an interpreter
# (python3.X on PATH, else pyenv's 3.X.*), makes a venv of its own (.venv-py3.X), installs the
# project with its test extra and the newest wheels the pins allow, and runs pytest there.
# PYTHONS="3.11 3.12" picks the versions; PYTEST_ARGS are passed on.  It prints one line per
# version and fails if any version that was found fails; a version not found is reported and skipped.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

lowest=$(sed -n 's/^requires-python *= *">=3\.\([0-9]*\)".*/\1/p' pyproject.toml)
[ -n "$lowest" ] || { echo "test-pythons: cannot read requires-python from pyproject.toml" >&2; exit 2; }
versions=${PYTHONS:-$(seq -f "3.%g" "$lowest" 13 | tr '\n' ' ')}

find_python() {
  local v=$1 candidate
  if candidate=$(command -v "python$v") && "$candidate" -c "" >/dev/null 2>&1; then echo "$candidate"; return 0; fi
  if command -v pyenv >/dev/null 2>&1; then
    for candidate in "$(pyenv root)"/versions/"$v".*/bin/python"$v"; do
      [ -x "$candidate" ] && "$candidate" -c "" >/dev/null 2>&1 && { echo "$candidate"; return 0; }
    done
  fi
  return 1
}

summary=()
status=0
for v in $versions; do
  if ! python=$(find_python "$v"); then
    summary+=("python$v: not found on this machine, skipped")
    continue
  fi
  env=".venv-py$v"
  echo "=== python$v ($python) in $env"
  start=$SECONDS
  if [ ! -x "$env/bin/python" ]; then "$python" -m venv "$env" || { summary+=("python$v: venv failed"); status=1; continue; }; fi
  if ! { "$env/bin/python" -m pip install --quiet --upgrade pip &&
         "$env/bin/python" -m pip install --quiet --upgrade --upgrade-strategy eager -e '.[test]'; }; then
    summary+=("python$v: install failed"); status=1; continue
  fi
  SMOOTHPATH_TEST_CHROMIUM="${CHROMIUM:-/usr/bin/chromium}" "$env/bin/python" -m pytest -p no:cacheprovider ${PYTEST_ARGS:-} 2>&1 | tee "$env/pytest.log" | tail -n 3
  code=${PIPESTATUS[0]}
  line=$(grep -E '[0-9]+ (passed|failed)' "$env/pytest.log" | tail -n 1)
  if [ "$code" -eq 0 ]; then
    summary+=("python$v: passed: $line ($((SECONDS - start)) s)")
  else
    [ "$code" -eq 5 ] && line="pytest collected no tests"
    summary+=("python$v: FAILED (exit $code): $line (log: $env/pytest.log)"); status=1
  fi
done
echo "=== test-pythons"
printf '%s\n' "${summary[@]}"
exit $status
