#!/usr/bin/env bash
# How tests/data/schema2_{fixed,remeshed}.h5 were made: run files of schema coarsen-run/2,
# written by the code of commit 21aeb4f (the last version that wrote schema 2) and killed
# (SIGKILL, through the test hook COARSEN_TEST_CRASH) part-way, so that they hold a checkpoint to
# resume from. Run from the repository root of a checkout of that commit:
#   git worktree add /tmp/schema2 21aeb4f && cd /tmp/schema2 && bash <this repo>/tests/data/make_schema2_fixtures.sh <this repo>/tests/data
set -u
dest=${1:?usage: make_schema2_fixtures.sh DEST_DIR}
export PYTHONPATH=$PWD
# fixed grid, n = 3/2: a checkpoint at every output, killed right after output 10
rm -f "$dest/schema2_fixed.h5"
COARSEN_TEST_CRASH=output:10 python -m coarsen run "$dest/schema2_fixed.toml" \
    --out "$dest/schema2_fixed.h5" --checkpoint-every 1e-9 --no-progress
# remeshed, n = 0: checkpoints only at the start and at remeshes, killed right after output 22
rm -f "$dest/schema2_remeshed.h5"
COARSEN_TEST_CRASH=output:22 python -m coarsen run "$dest/schema2_remeshed.toml" \
    --out "$dest/schema2_remeshed.h5" --checkpoint-every 1e9 --no-progress
rm -f "$dest"/schema2_*.h5.prev "$dest"/schema2_*.h5.tmp
# the libraries whose machine code wrote them: bit-for-bit equality with this version's runs
# holds only under the same ones (tests/test_api.py compares to round-off otherwise)
python -c "import json, sys, numpy, numba, llvmlite; json.dump({'numpy': numpy.__version__, 'numba': numba.__version__, 'llvmlite': llvmlite.__version__}, open(sys.argv[1], 'w'), indent=1)" "$dest/schema2_machine.json"
python -c "import h5py, sys; [print(p, h5py.File(p, 'r').attrs['schema'], h5py.File(p, 'r').attrs['status']) for p in sys.argv[1:]]" "$dest"/schema2_*.h5
