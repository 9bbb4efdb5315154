#!/bin/sh
# Print the path of a Python >= 3.12 (with venv) found on PATH or under `pyenv root`.
# Exit 1 with a message on stderr if there is none.
check() {
    "$1" -c 'import sys, venv; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1
}
for cand in "${PYTHON:-}" python3.12 python3.13 python3 python; do
    [ -n "$cand" ] || continue
    path=$(command -v "$cand" 2>/dev/null) || continue
    if check "$path"; then echo "$path"; exit 0; fi
done
root=$(pyenv root 2>/dev/null || echo "${PYENV_ROOT:-$HOME/.pyenv}")
for path in $(ls -d "$root"/versions/3.1[2-9]*/bin/python3 2>/dev/null | sort -V); do
    if check "$path"; then echo "$path"; exit 0; fi
done
echo "error: no Python >= 3.12 found on PATH or under pyenv ($root/versions); install one (e.g. 'pyenv install 3.12') or set PYTHON=/path/to/python3.12" >&2
exit 1
