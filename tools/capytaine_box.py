"""Reference data for the floating-box check of the wave model: capytaine (BEM, linear potential
flow) for a 2.0 x 1.0 x 0.4 m box floating at its waterline, CG at the centre of buoyancy,
in waves travelling along +x (following sea), deep water.

    python tools/capytaine_box.py [OUT.json]     (default test/data/waves/capytaine_box.json)

Writes, per wave frequency w [rad/s]: added mass and radiation damping of surge, heave, pitch
(about the waterline origin), the excitation force (Froude-Krylov + diffraction) per unit
amplitude, the hydrostatic stiffness and mass matrices, and the response amplitude operators
of surge, heave and pitch (capytaine's post_pro.rao: m/m, rad/m). Frames: capytaine's (x
forward, y port, z up); the test compares magnitudes. Needs `pip install capytaine` (about
20 s on one core); test/core/test_core_wave_box.py reruns it when capytaine is installed.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

LENGTH, BEAM, DRAFT = 2.0, 1.0, 0.4          # m
RHO, G = 1025.0, 9.81
OMEGAS = (1.0, 1.5, 2.0, 2.5, 3.0)           # rad/s: wavelengths 62 .. 6.8 m (31 .. 3.4 L)
DOFS = ("Surge", "Heave", "Pitch")
RESOLUTION = (16, 8, 4)                       # panels along L, B, 2 T


def compute(omegas=OMEGAS, resolution=RESOLUTION) -> dict:
    import capytaine as cpt

    mesh = cpt.mesh_parallelepiped(size=(LENGTH, BEAM, 2 * DRAFT), center=(0, 0, 0),
                                   resolution=resolution).immersed_part()
    body = cpt.FloatingBody(mesh=mesh, dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)),
                            center_of_mass=(0, 0, -DRAFT / 2), mass=RHO * LENGTH * BEAM * DRAFT,
                            name="box")
    body = body.immersed_part() if hasattr(body, "immersed_part") else body
    body.inertia_matrix = body.compute_rigid_body_inertia(rho=RHO)
    body.hydrostatic_stiffness = body.compute_hydrostatic_stiffness(rho=RHO, g=G)
    problems = []
    for w in omegas:
        problems += [cpt.RadiationProblem(body=body, radiating_dof=d, omega=w, rho=RHO, g=G)
                     for d in body.dofs]
        problems.append(cpt.DiffractionProblem(body=body, wave_direction=0.0, omega=w,
                                               rho=RHO, g=G))
    solver = cpt.BEMSolver()
    ds = cpt.assemble_dataset(solver.solve_all(problems, progress_bar=False))
    rao = cpt.post_pro.rao(ds, wave_direction=0.0)
    out = {"box": {"length": LENGTH, "beam": BEAM, "draft": DRAFT}, "rho": RHO, "g": G,
           "resolution": list(resolution), "capytaine": cpt.__version__,
           "dofs": list(DOFS), "omega": list(map(float, omegas)),
           "mass": float(RHO * LENGTH * BEAM * DRAFT)}
    sel = {"radiating_dof": list(DOFS), "influenced_dof": list(DOFS)}
    out["added_mass"] = ds["added_mass"].sel(**sel).values.tolist()
    out["radiation_damping"] = ds["radiation_damping"].sel(**sel).values.tolist()
    exc = (ds["excitation_force"] if "excitation_force" in ds
           else ds["Froude_Krylov_force"] + ds["diffraction_force"])
    exc = exc.sel(wave_direction=0.0, influenced_dof=list(DOFS)).values
    out["excitation_re"], out["excitation_im"] = exc.real.tolist(), exc.imag.tolist()
    r = rao.sel(radiating_dof=list(DOFS)).values.reshape(len(omegas), len(DOFS))
    out["rao_abs"] = np.abs(r).tolist()
    out["hydrostatic_stiffness"] = (np.asarray(body.hydrostatic_stiffness.sel(
        influenced_dof=list(DOFS), radiating_dof=list(DOFS)))).tolist()
    out["inertia"] = np.asarray(body.inertia_matrix.sel(
        influenced_dof=list(DOFS), radiating_dof=list(DOFS))).tolist()
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0]) if argv else (Path(__file__).resolve().parents[1] / "test" / "data"
                                       / "waves" / "capytaine_box.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(compute(), indent=1) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
