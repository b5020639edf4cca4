import numpy as np

import closerange


def test_help_lists_commands(run_cli):
    result = run_cli("--help")
    assert result.returncode == 0
    for command in ("run", "demo", "simulate", "bench"):
        assert command in result.stdout


def test_lattice_binding_matches_spec():
    lattice = closerange.Lattice(0.1, [-2.5, -2.5, 0.0], [2.5, 2.5, 2.2])
    assert list(lattice.dims) == [50, 50, 22]
    assert list(lattice.cell_of(np.array([-0.01, 0.0, 0.19]))) == [-1, 0, 1]
