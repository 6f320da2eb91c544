"""The equilibrate stage's chemistry check (bonds guessed from distances by MDAnalysis)."""
import numpy as np

from mdprops.stages.common import chemistry_check

# ethane, C-C 1.54 A, C-H 1.09 A (staggered), in a 20 A box; ids 1-2 carbon, 3-8 hydrogen
_ETHANE = np.array([[10.0, 10.0, 10.0], [11.54, 10.0, 10.0],
                    [9.64, 11.03, 10.0], [9.64, -0.51 + 10.0, 10.89], [9.64, -0.51 + 10.0, 9.11],
                    [11.90, 8.97, 10.0], [11.90, 10.51, 10.89], [11.90, 10.51, 9.11]])


def _write(path, xyz, copies=1):
    types = [1, 1, 2, 2, 2, 2, 2, 2]
    lines = ["test", "", f"{8 * copies} atoms", "2 atom types", "", "0.0 20.0 xlo xhi", "0.0 20.0 ylo yhi",
             "0.0 20.0 zlo zhi", "", "Masses", "", "1 12.011000", "2 1.008000", "", "Atoms # charge", ""]
    k = 1
    for c in range(copies):
        for t, p in zip(types, xyz):
            q = p + np.array([0.0, 0.0, 5.0 * c])
            lines.append(f"{k} {t} 0.0 {q[0]:.5f} {q[1]:.5f} {q[2]:.5f}")
            k += 1
    path.write_text("\n".join(lines) + "\n")
    return path


def test_intact_molecules_pass(tmp_path):
    ref = _write(tmp_path / "ref.data", _ETHANE, copies=2)
    moved = _ETHANE + 0.05 * np.sin(np.arange(24)).reshape(8, 3)   # thermal jiggle, bonds kept
    fin = _write(tmp_path / "fin.data", moved, copies=2)
    res = chemistry_check(ref, fin, units=2)
    assert res["ok"], res
    assert res["bonds_start"] == res["bonds_final"] == 14          # 7 bonds per ethane
    assert res["fragments_final"] == 2 and res["formula"] == {"C": 4, "H": 12, "N": 0, "O": 0}


def test_broken_bond_fails(tmp_path):
    ref = _write(tmp_path / "ref.data", _ETHANE)
    torn = _ETHANE.copy()
    torn[2] += [-3.0, 0.0, 0.0]                                      # one H pulled off
    res = chemistry_check(ref, _write(tmp_path / "fin.data", torn), units=1)
    assert not res["ok"]
    assert res["bonds_broken"] == 1 and res["bonds_formed"] == 0 and res["fragments_final"] == 2
    assert res["examples_broken"] == [[1, 3]]
