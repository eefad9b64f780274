"""Point-cloud and mesh file I/O.

:func:`load_cloud` reads any supported file into ``points (n, 3) float64`` (metres) and
``colors (n, 3) uint8 | None``; :func:`save_cloud` writes PLY and PCD, whole or not at
all (:func:`kb.files.atomic_write`). Binary PLY and PCD bodies are read straight into a
record array whose dtype the header gives, which costs about as much as reading the
bytes; meshes (OBJ, STL, OFF, PLY with faces; GLB through trimesh) are parsed here too and
sampled uniformly over their surface (:func:`sample_mesh`).

Supported point-cloud formats:

- PLY: ``ascii``, ``binary_little_endian``, ``binary_big_endian``; a ``vertex`` element
  with ``x y z`` and optional colour ``red green blue`` (or ``r g b``, ``diffuse_red …``)
  as integers 0-255 or floats 0-1. A PLY with a non-empty ``face`` element is a mesh.
- PCD (PCL v0.7): ``DATA ascii``, ``binary`` and ``binary_compressed`` (LZF); fields
  ``x y z`` (COUNT 1) and optional ``rgb``/``rgba`` packed in a float or unsigned int;
  other fields, of any COUNT, are skipped.
- XYZ / CSV / TXT: whitespace or comma separated, an optional header line naming the
  columns, optional ``r g b`` columns (0-255, or 0-1 floats).
- NPY / NPZ: an ``(n, 3)`` or ``(n, 6)`` array of floats or integers (the last three
  columns colour), or a record array with ``x y z`` (and ``red green blue``) fields; an
  NPZ holds ``points`` (and optionally ``colors``) or a single array. Never a pickle.

Damaged or hostile files: every reader reads its header first and checks what it declares
against the file's size before allocating anything for it (:mod:`.limits`: LZF at most
88-fold, an NPZ member at most 64 times the file), and refuses a bad file with a one-line
``ValueError`` that names the file and the line or field at fault, without repeating the
file's own words.

Modules, each importing only those above it: :mod:`.limits` (reading budgets, headers,
records), :mod:`.arrays` (points and colours as returned), :mod:`.tables` (numbers written
as text), :mod:`.units` (unit and frame checks), :mod:`.triangles` (polygons to triangles,
surface sampling); one per format: :mod:`.ply`, :mod:`.pcd` (with LZF), :mod:`.text`,
:mod:`.numpy_files`, :mod:`.meshes` (OBJ, STL, OFF, GLB; :data:`MESH_EXTENSIONS`); and
:mod:`.clouds` (``load_cloud``, ``save_cloud``, the suffix dispatch and
:data:`CLOUD_EXTENSIONS`).
"""

from .clouds import CLOUD_EXTENSIONS, SUPPORTED_EXTENSIONS, load_cloud, save_cloud
from .meshes import MESH_EXTENSIONS, sample_mesh
from .pcd import lzf_decompress
from .units import check_metres, check_table_frame, guess_extent, lowest_point_on_table

__all__ = [
    "load_cloud",
    "save_cloud",
    "sample_mesh",
    "lzf_decompress",
    "guess_extent",
    "check_metres",
    "check_table_frame",
    "lowest_point_on_table",
    "CLOUD_EXTENSIONS",
    "MESH_EXTENSIONS",
    "SUPPORTED_EXTENSIONS",
]
