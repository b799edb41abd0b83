#!/usr/bin/python3
"""Read hopperflow's VTK output back with VTK's own readers (Debian python3-vtk9).

    /usr/bin/python3 tools/vtk_check.py FILE.vtp|FILE.vti|FILE.pvd [--points N]
                                        [--arrays a,b,...] [--gas-arrays a,b,...] [--pattern]

Prints the number of points, cells and the point (and cell) arrays of each dataset; exits 1
when a file cannot be read or does not match --points / --arrays (the particles, part 0 of a
.pvd) or --gas-arrays (the gas grids, .vti, part 2: point or cell arrays, all finite). --pattern checks the test pattern of
tests/unit/test_vtk.c (x = (i, 2i, 3i)/8, velocity (i, -i, i/2), id 1000 + i) bit for bit.
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

try:
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
except ImportError:
    sys.exit("vtk_check.py: VTK's Python modules are missing; run scripts/install-deps "
             "(Debian package python3-vtk9) and call /usr/bin/python3")


def read_vtp(path):
    r = vtkXMLImageDataReader() if path.endswith(".vti") else vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() or r.GetOutput() is None:
        raise SystemExit(f"{path}: VTK could not read it")
    return r.GetOutput()


def check(path, args):
    data = read_vtp(path)
    npts, ncells = data.GetNumberOfPoints(), data.GetNumberOfCells()
    pd = data.GetPointData()
    names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
    cd = data.GetCellData()
    cnames = [cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())]
    print(f"{path}: {npts} points, {ncells} cells, arrays {names} {cnames}")
    for a in (args.gas_arrays.split(",") if getattr(args, "gas_arrays", None) else []):
        arr = pd.GetArray(a) if a in names else cd.GetArray(a) if a in cnames else None
        if arr is None:
            raise SystemExit(f"{path}: array {a} missing")
        import numpy as np
        if not np.all(np.isfinite(vtk_to_numpy(arr))):
            raise SystemExit(f"{path}: array {a} has non-finite values")
    if args.points is not None and npts != args.points:
        raise SystemExit(f"{path}: {npts} points, expected {args.points}")
    for a in (args.arrays.split(",") if args.arrays else []):
        if a not in names:
            raise SystemExit(f"{path}: array {a} missing")
    if args.pattern:
        import numpy as np
        i = np.arange(npts, dtype=float)
        x = vtk_to_numpy(data.GetPoints().GetData())
        v = vtk_to_numpy(pd.GetArray("velocity"))
        ids = vtk_to_numpy(pd.GetArray("id"))
        assert np.array_equal(x, 0.125 * np.stack([i, 2 * i, 3 * i], axis=1)), "positions"
        assert np.array_equal(v, np.stack([i, -i, 0.5 * i], axis=1)), "velocity"
        assert np.array_equal(ids, 1000 + np.arange(npts)), "id"
        assert ncells == npts, "one vertex per point"
    return data


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--points", type=int)
    ap.add_argument("--arrays")
    ap.add_argument("--gas-arrays")
    ap.add_argument("--pattern", action="store_true")
    args = ap.parse_args()
    if args.file.endswith(".pvd"):
        root = ET.parse(args.file).getroot()
        sets = root.findall("./Collection/DataSet")
        if not sets:
            raise SystemExit(f"{args.file}: empty collection")
        base = os.path.dirname(args.file)
        for ds in sets:
            print(f"t = {float(ds.get('timestep')):g}, part {ds.get('part')}:", end=" ")
            sub = argparse.Namespace(**vars(args))
            if ds.get("part") != "0":
                sub.points = sub.arrays = None
                sub.pattern = False
            if ds.get("part") != "2":
                sub.gas_arrays = None
            check(os.path.join(base, ds.get("file")), sub)
    else:
        check(args.file, args)


if __name__ == "__main__":
    main()
