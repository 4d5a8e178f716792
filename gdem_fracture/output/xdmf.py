"""XDMF index of the field snapshots, for ParaView (File > Open > fields.xdmf).

Geometry and topology come from results.h5 (/system/reference, /system/cells); each
snapshot's displacement and velocity from its own fields/NNNNN.h5. A run on MPI ranks: per time a
spatial collection of the ranks' pieces (``write_xdmf_pieces``; ``output.field_snapshots``).
"""
from __future__ import annotations

from pathlib import Path


def write_xdmf(path: Path, h5_name: str, n_nodes: int, n_tets: int, snapshots: list[tuple[float, str]]):
    """Write a temporal collection; ``snapshots`` = [(time, snapshot file relative to path), ...]."""
    geo = (f'<Geometry GeometryType="XYZ"><DataItem Dimensions="{n_nodes} 3" NumberType="Float" '
           f'Precision="8" Format="HDF">{h5_name}:/system/reference</DataItem></Geometry>')
    topo = (f'<Topology TopologyType="Tetrahedron" NumberOfElements="{n_tets}"><DataItem '
            f'Dimensions="{n_tets} 4" NumberType="Int" Precision="8" Format="HDF">'
            f'{h5_name}:/system/cells</DataItem></Topology>')
    grids = []
    for t, snapshot in snapshots:
        attrs = "".join(
            f'<Attribute Name="{name}" AttributeType="Vector" Center="Node"><DataItem '
            f'Dimensions="{n_nodes} 3" NumberType="Float" Precision="8" Format="HDF">'
            f'{snapshot}:/{name}</DataItem></Attribute>'
            for name in ("displacement", "velocity")
        )
        grids.append(f'<Grid Name="t{t:.9e}" GridType="Uniform"><Time Value="{t:.12e}"/>{topo}{geo}{attrs}</Grid>')
    _write_temporal(path, grids)


def _write_temporal(path: Path, grids: list[str]) -> None:
    """The document of a temporal collection of ``grids``, written to a temporary file and renamed."""
    text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0"><Domain>'
            '<Grid Name="fields" GridType="Collection" CollectionType="Temporal">\n'
            + "\n".join(grids) + "\n</Grid></Domain></Xdmf>\n")
    tmp = Path(path).with_suffix(".xdmf.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def write_xdmf_pieces(path: Path, pieces: list[tuple[str, int, int]], snapshots: list[tuple[float, str]]):
    """Write a temporal collection of spatial collections, one grid per rank's piece (a run on
    MPI ranks: ``output.field_snapshots``); ``pieces`` = [(piece file, n_points, n_cells)] in rank
    order, ``snapshots`` = [(time, snapshot folder)], both relative to ``path``'s folder."""
    steps = []
    for t, snapshot in snapshots:
        grids = []
        for r, (piece, n, nc) in enumerate(pieces):
            geo = (f'<Geometry GeometryType="XYZ"><DataItem Dimensions="{n} 3" NumberType="Float" '
                   f'Precision="8" Format="HDF">{piece}:/reference</DataItem></Geometry>')
            topo = (f'<Topology TopologyType="Tetrahedron" NumberOfElements="{nc}"><DataItem '
                    f'Dimensions="{nc} 4" NumberType="Int" Precision="8" Format="HDF">{piece}:/cells</DataItem>'
                    '</Topology>')
            attrs = "".join(
                f'<Attribute Name="{name}" AttributeType="Vector" Center="Node"><DataItem '
                f'Dimensions="{n} 3" NumberType="Float" Precision="8" Format="HDF">'
                f'{snapshot}/rank_{r:04d}.h5:/{name}</DataItem></Attribute>'
                for name in ("displacement", "velocity"))
            grids.append(f'<Grid Name="rank{r}" GridType="Uniform">{topo}{geo}{attrs}</Grid>')
        steps.append(f'<Grid Name="t{t:.9e}" GridType="Collection" CollectionType="Spatial">'
                     f'<Time Value="{t:.12e}"/>{"".join(grids)}</Grid>')
    _write_temporal(path, steps)
