#!/usr/bin/env bash
# Batches of co-simulation runs, locally in up to N process sets at once or as a SLURM job array: a batch file
# (TOML) lists the runs — job files with overrides, and sweeps of job keys or options expanded into runs — and
# each run is one scripts/cosim.sh process set with its own prefix and results folder.
#
# usage: scripts/batch.sh [--jobs N] [--out DIR] [--debug] [--no-build] BATCH.toml      the whole batch, locally
#        scripts/batch.sh --task K [--out DIR] [--debug] [--no-build] BATCH.toml       run K only (an array task)
#        scripts/batch.sh --slurm FILE [--sbatch OPT]... [--out DIR] [--debug] BATCH.toml   write a job array
#        scripts/batch.sh --index [--out DIR] BATCH.toml                               gather batch.json / .csv
#        scripts/batch.sh --list BATCH.toml                                            the runs, numbered
#
# `scripts/batch.sh --help` says more; the batch file's format is in scripts/batch_file.py (README "Batches and
# clusters"). The work is done by scripts/batch.py (python 3.11 or later: tomllib).
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if ! command -v python3 > /dev/null 2>&1; then
    echo "batch.sh: python3 (3.11 or later) is needed" >&2; exit 2
fi
exec python3 "$root/scripts/batch.py" "$@"
