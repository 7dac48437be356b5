"""2-D RANS of a demo-car wing's sections: the near-wall mesh against a resolved reference (issue 14).

Run by hand (OpenFOAM v1912 on PATH, ``WM_PROJECT_DIR`` set):
``python benchmarks/wing2d.py OUT --wing front --level 3 --near-wall csm --run``, then read the printed
lift coefficient. Results: docs/validation.md ("Session 6") and benchmarks/RESULTS.md.

The case: the wing's element outlines (:func:`cfdsetup.democar.wing_sections`, floor frame) extruded
through a one-cell slab, snappyHexMesh (surface level ``--level`` on an 80 mm background: 80/2^level mm),
``extrudeMesh`` from the slab's front face to a one-cell 2-D mesh (front and back ``empty``), simpleFoam
with k-omega SST at 11 m/s (inlet I 1 %, nu_t/nu 10). The front wing's ground is the floor frame's
z = -0.035 m (the demo case's ride height, unrolled) and moves with the air; the rear wing is in free air.
Near wall (``--near-wall``): ``none`` (the snapped surface cell, nutUSpaldingWallFunction), ``csm`` (the
stack csm's case gives a wing at 11 m/s: 3 layers from 2.69 mm, expansion 1.25, same layer controls as
templates/openfoam/snappyHexMeshDict.j2), ``lowre`` (16 layers from 0.025 mm, nutLowReWallFunction:
y+ ~1-6, the resolved reference). ``--slot-levels N`` refines a +-30 mm box around each slot's narrowest point
to the surface level + N, as the 3-D case's slot zones do (default preset: 10 mm wing cells, 2.5 mm slots:
``--level 3 --slot-levels 2``; docs/validation.md "Session 7"). Lift coefficient: per unit span over the
wing's total chord (its x extent).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import trimesh

from cfdsetup import democar

V_M_S, RIDE_M, NU, RHO, SLAB_M, SPAN_M, BG_M = 11.0, 0.035, 1.5e-5, 1.225, 0.04, 0.02, 0.08
NEAR_WALL = {"none": None, "csm": (3, 0.00268609, 1.25), "lowre": (16, 2.5e-5, 1.25)}
HDR = "FoamFile {{ version 2.0; format ascii; class {cls}; object {obj}; }}\n"


def _write(path: Path, obj: str, body: str, cls: str = "dictionary") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HDR.format(cls=cls, obj=obj) + body)


def slot_centres(secs: list[np.ndarray]) -> list[np.ndarray]:
    """Each slot's narrowest point: the midpoint of the closest outline points of consecutive elements."""
    out = []
    for a, b in zip(secs[:-1], secs[1:], strict=True):
        d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
        i, j = np.unravel_index(np.argmin(d), d.shape)
        out.append(0.5 * (a[i] + b[j]))
    return out


def write_case(out: Path, wing: str, level: int, near_wall: str, iterations: int,
               slot_levels: int = 0) -> dict[str, float]:
    w = democar.FRONT_WING if wing == "front" else democar.REAR_WING
    secs = democar.wing_sections(w)
    pts = np.concatenate(secs)
    x0, x1, z0, z1 = pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()
    meshes = [trimesh.Trimesh(*democar._arrays(democar._extrude_y(s, -0.2, 0.2)), process=False) for s in secs]
    stl = out / "constant" / "triSurface" / "wing.stl"
    stl.parent.mkdir(parents=True, exist_ok=True)
    trimesh.util.concatenate(meshes).export(stl)
    ground = wing == "front"
    zlo, zhi, xlo, xhi = (-RIDE_M if ground else z0 - 3.0), z1 + 3.0, x0 - 6.0, x1 + 3.0
    nx, nz = round((xhi - xlo) / BG_M), round((zhi - zlo) / BG_M)
    s = SLAB_M
    _write(out / "system" / "blockMeshDict", "blockMeshDict", f"""convertToMeters 1;
vertices (({xlo} {-s} {zlo}) ({xhi} {-s} {zlo}) ({xhi} {s} {zlo}) ({xlo} {s} {zlo})
          ({xlo} {-s} {zhi}) ({xhi} {-s} {zhi}) ({xhi} {s} {zhi}) ({xlo} {s} {zhi}));
blocks (hex (0 1 2 3 4 5 6 7) ({nx} 1 {nz}) simpleGrading (1 1 1));
boundary (inlet {{ type patch; faces ((1 2 6 5)); }} outlet {{ type patch; faces ((0 4 7 3)); }}
  ground {{ type wall; faces ((0 3 2 1)); }} top {{ type patch; faces ((4 5 6 7)); }}
  front {{ type patch; faces ((0 1 5 4)); }} back {{ type patch; faces ((3 7 6 2)); }});
""")
    nw = NEAR_WALL[near_wall]
    gap = (f"ggap {{ type searchableBox; min ({x0 - 0.1} -1 {zlo - 0.01}); max ({x1 + 0.05} 1 {z0}); }}" if ground else "")
    gap_r = f"ggap {{ mode inside; levels ((1e15 {level - 1})); }}" if ground else ""
    if slot_levels:
        for k, c in enumerate(slot_centres(secs)):
            gap += f" slot{k} {{ type searchableBox; min ({c[0] - 0.03} -1 {c[1] - 0.03}); max ({c[0] + 0.03} 1 {c[1] + 0.03}); }}"
            gap_r += f" slot{k} {{ mode inside; levels ((1e15 {level + slot_levels})); }}"
    layers = ("" if nw is None else
              f"layers {{ wing {{ nSurfaceLayers {nw[0]}; }} }} firstLayerThickness {nw[1]}; expansionRatio {nw[2]}; "
              f"minThickness {0.3 * nw[1]};")
    _write(out / "system" / "snappyHexMeshDict", "snappyHexMeshDict", f"""
castellatedMesh true; snap true; addLayers {"false" if nw is None else "true"};
geometry {{ wing.stl {{ type triSurfaceMesh; name wing; }}
  near {{ type searchableBox; min ({x0 - 0.08} -1 {z0 - 0.08}); max ({x1 + 0.06} 1 {z1 + 0.08}); }}
  wake {{ type searchableBox; min ({x0 - 1.2} -1 {z0 - 0.25}); max ({x1 + 0.3} 1 {z1 + 0.35}); }} {gap} }}
castellatedMeshControls {{ maxLocalCells 2000000; maxGlobalCells 4000000; minRefinementCells 0;
  nCellsBetweenLevels 3; maxLoadUnbalance 0.1; resolveFeatureAngle 20; allowFreeStandingZoneFaces false; features ();
  refinementSurfaces {{ wing {{ level ({level} {level}); patchInfo {{ type wall; }} }} }}
  refinementRegions {{ near {{ mode inside; levels ((1e15 {level - 1})); }} wake {{ mode inside; levels ((1e15 {level - 3})); }}
    {gap_r} }}
  locationInMesh ({x1 + 1.0} 0 {z1 + 1.0}); }}
snapControls {{ nSmoothPatch 3; tolerance 2.0; nSolveIter 100; nRelaxIter 5; nFeatureSnapIter 10;
  implicitFeatureSnap true; explicitFeatureSnap false; multiRegionFeatureSnap false; }}
addLayersControls {{ relativeSizes false; {layers} nGrow 0; featureAngle 180; slipFeatureAngle 30; nRelaxIter 3;
  nSmoothSurfaceNormals 1; nSmoothNormals 3; nSmoothThickness 10; maxFaceThicknessRatio 0.5;
  maxThicknessToMedialRatio 0.3; minMedialAxisAngle 90; nBufferCellsNoExtrude 0; nLayerIter 50; }}
meshQualityControls {{ maxNonOrtho 65; maxBoundarySkewness 20; maxInternalSkewness 4; maxConcave 80; minVol 1e-13;
  minTetQuality -1e30; minArea -1; minTwist 0.02; minDeterminant 0.001; minFaceWeight 0.05; minVolRatio 0.01;
  minTriangleTwist -1; nSmoothScale 4; errorReduction 0.75; }}
mergeTolerance 1e-6;
""")
    _write(out / "system" / "extrudeMeshDict", "extrudeMeshDict", f"""constructFrom patch; sourceCase "."; sourcePatches (front);
exposedPatchName back; flipNormals false; extrudeModel linearNormal; nLayers 1; expansionRatio 1.0;
linearNormalCoeffs {{ thickness {SPAN_M}; }} mergeFaces false; mergeTol 0;
""")
    _write(out / "system" / "controlDict", "controlDict", f"""application simpleFoam; startFrom latestTime; startTime 0;
stopAt endTime; endTime {iterations}; deltaT 1; writeControl timeStep; writeInterval {iterations}; purgeWrite 1;
runTimeModifiable true;
functions {{ forces {{ type forces; libs ("libforces.so"); patches (wing); rho rhoInf; rhoInf {RHO}; CofR (0 0 0);
  writeControl timeStep; writeInterval 1; }} }}
""")
    _write(out / "system" / "fvSchemes", "fvSchemes", """ddtSchemes { default steadyState; }
gradSchemes { default Gauss linear; grad(U) cellLimited Gauss linear 1; grad(k) cellLimited Gauss linear 1;
  grad(omega) cellLimited Gauss linear 1; }
divSchemes { default none; div(phi,U) bounded Gauss linearUpwind grad(U); div(phi,k) bounded Gauss upwind;
  div(phi,omega) bounded Gauss upwind; div((nuEff*dev2(T(grad(U))))) Gauss linear; }
laplacianSchemes { default Gauss linear limited 0.5; } interpolationSchemes { default linear; }
snGradSchemes { default limited 0.5; } wallDist { method meshWave; }
""")
    _write(out / "system" / "fvSolution", "fvSolution", """solvers {
  p { solver GAMG; smoother GaussSeidel; tolerance 1e-7; relTol 0.01; }
  "(U|k|omega)" { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0.1; } }
SIMPLE { nNonOrthogonalCorrectors 1; consistent yes; }
relaxationFactors { equations { U 0.7; "(k|omega)" 0.7; } }
""")
    _write(out / "constant" / "transportProperties", "transportProperties", f"transportModel Newtonian; nu {NU};\n")
    _write(out / "constant" / "turbulenceProperties", "turbulenceProperties",
           "simulationType RAS; RAS { RASModel kOmegaSST; turbulence on; printCoeffs off; }\n")
    k = 1.5 * (0.01 * V_M_S) ** 2
    om = k / (10.0 * NU)
    nut_wall = "nutLowReWallFunction" if near_wall == "lowre" else "nutUSpaldingWallFunction"
    walls = {"U": "type noSlip;", "p": "type zeroGradient;", "k": f"type kqRWallFunction; value uniform {k};",
             "omega": f"type omegaWallFunction; value uniform {om};", "nut": f"type {nut_wall}; value uniform 0;"}
    fields = {"U": ("volVectorField", "[0 1 -1 0 0 0 0]", f"(-{V_M_S} 0 0)"), "p": ("volScalarField", "[0 2 -2 0 0 0 0]", "0"),
              "k": ("volScalarField", "[0 2 -2 0 0 0 0]", str(k)), "omega": ("volScalarField", "[0 0 -1 0 0 0 0]", str(om)),
              "nut": ("volScalarField", "[0 2 -1 0 0 0 0]", "0")}
    for name, (cls, dim, val) in fields.items():
        calc = "type calculated; value uniform 0;"
        inlet = {"p": "type zeroGradient;", "nut": calc}.get(name, f"type fixedValue; value uniform {val};")
        outlet = {"p": "type fixedValue; value uniform 0;", "nut": calc}.get(
            name, f"type inletOutlet; inletValue uniform {val}; value uniform {val};")
        top = {"U": "type slip;", "p": "type slip;", "nut": calc}.get(name, "type zeroGradient;")
        gnd = (walls[name] if name != "U" else f"type fixedValue; value uniform (-{V_M_S} 0 0);") if ground else top
        _write(out / "0.orig" / name, name, f"""dimensions {dim}; internalField uniform {val};
boundaryField {{ inlet {{ {inlet} }} outlet {{ {outlet} }} top {{ {top} }} ground {{ {gnd} }} wing {{ {walls[name]} }}
  front {{ type empty; }} back {{ type empty; }} }}
""", cls=cls)
    meta = {"chord_m": float(x1 - x0), "q_pa": 0.5 * RHO * V_M_S**2, "span_m": SPAN_M, "wing": wing, "level": level,
            "surface_cell_m": BG_M / 2**level, "near_wall": near_wall, "slot_levels": slot_levels}
    (out / "meta.json").write_text(json.dumps(meta, indent=1))
    return meta


def run(out: Path) -> None:
    def sh(*cmd: str) -> None:
        with open(out / f"log.{cmd[0]}", "w") as log:
            subprocess.run(cmd, cwd=out, stdout=log, stderr=subprocess.STDOUT, check=True)

    sh("blockMesh")
    sh("snappyHexMesh", "-overwrite")
    sh("extrudeMesh")  # replaces constant/polyMesh with the one-cell 2-D mesh
    for f in ("cellLevel", "pointLevel", "level0Edge", "surfaceIndex"):
        (out / "constant" / "polyMesh" / f).unlink(missing_ok=True)
    b = out / "constant" / "polyMesh" / "boundary"
    b.write_text(re.sub(r"((?:front|back)\s*\{\s*type\s+)patch;", r"\1empty;", b.read_text()))
    subprocess.run(["cp", "-r", "0.orig", "0"], cwd=out, check=True)
    sh("simpleFoam")


def lift(out: Path) -> dict[str, float]:
    """Downforce coefficient on the total chord: tail mean over the last 20 % and half its range."""
    meta = json.loads((out / "meta.json").read_text())
    rows = [[float(x) for x in line.replace("(", " ").replace(")", " ").split()[:4]]
            for f in sorted(out.glob("postProcessing/forces/*/force.dat"))
            for line in f.read_text().splitlines() if line.strip() and not line.startswith("#")]
    a = np.array(rows)
    tail = -a[max(0, len(a) - max(20, len(a) // 5)):, 3] / (meta["q_pa"] * meta["span_m"] * meta["chord_m"])
    return {"iterations": float(len(a)), "cl": float(tail.mean()), "cl_half_range": float(np.ptp(tail) / 2)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("output", type=Path)
    p.add_argument("--wing", choices=("front", "rear"), default="front")
    p.add_argument("--level", type=int, default=3, help="surface level: 80/2^level mm cells")
    p.add_argument("--near-wall", choices=tuple(NEAR_WALL), default="csm")
    p.add_argument("--iterations", type=int, default=1500)
    p.add_argument("--slot-levels", type=int, default=0, help="slot boxes at the surface level + this (0: none)")
    p.add_argument("--run", action="store_true")
    a = p.parse_args(argv)
    if a.output.exists():
        print(f"{a.output}: exists (remove it first)", file=sys.stderr)
        return 2
    meta = write_case(a.output, a.wing, a.level, a.near_wall, a.iterations, a.slot_levels)
    if a.run:
        run(a.output)
        print(json.dumps(meta | lift(a.output)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
