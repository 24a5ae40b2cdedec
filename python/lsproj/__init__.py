"""lsproj: least-squares projection of points onto raw point clouds.

    import lsproj
    xyz, attrs = lsproj.read("scan.las")
    thinned = lsproj.thin(xyz)                  # every point moved onto the cloud, as `lsproj thin`
    lsproj.write("thinned.las", thinned, attrs) # the input's header, records and attributes kept

Arrays are numpy (N, 3) float64 or float32; results are float64. Every call releases the GIL and
stops on Ctrl-C (KeyboardInterrupt); without threads=, OMP_NUM_THREADS and then
SLURM_CPUS_PER_TASK set the worker count, and results do not depend on it.
"""
import json as _json

from ._lsproj import (FormatError, Index, __version__, fit_surface, normals, project, thin, _Job, _Layout,
                      _normals_file, _param_names, _project_file, _read, _thin_file,
                      _translate_file, _write)

__all__ = ["Attributes", "FormatError", "Index", "__version__", "fit_surface", "normals", "normals_file", "project",
           "project_file", "read", "thin", "thin_file", "translate_file", "write"]


class Attributes(dict):
    """A file's per-point attributes (name -> 1-D numpy array, in the file's order), and how the
    file was encoded: write() reuses it for a file of the same format."""

    def __init__(self, columns=(), layout=None):
        super().__init__(columns)
        self.layout = layout


def read(path, *, scan=None):
    """read(path, *, scan=None) -> (xyz, attrs): the points of a PLY, XYZ/TXT/PTS, CSV, LAS, LAZ or E57
    file as an (N, 3) float64 array and its attributes (LAS dimensions by their names, colours,
    intensity, ...). scan: an E57 file's one scan, numbered from 0 (default: every scan, posed and
    merged); ValueError past the last or for another format.
    FileNotFoundError where the file is missing; FormatError (a ValueError) naming the file, the
    position and the problem where it is malformed."""
    xyz, columns, layout = _read(str(path), scan)
    return xyz, Attributes(columns, layout)


def write(path, xyz, attrs=None):
    """write(path, xyz, attrs=None): the points and attributes in the format the path's extension
    names, atomically (no partial file on failure). attrs from read() keep the file's encoding, so a
    file read and written unchanged to its own format keeps its bytes."""
    attrs = {} if attrs is None else attrs
    layout = getattr(attrs, "layout", None)
    _write(str(path), xyz, list(attrs.items()), layout)


def _job(threads, memory, temp, report, chunk_size, exact, progress, scan=None):
    return _Job(threads=threads, memory=memory, temp=None if temp is None else str(temp),
                report=None if report is None else str(report), chunk_size=chunk_size, exact=exact,
                progress=progress, scan=scan)


def thin_file(input, output, *, memory=None, threads=None, temp=None, report=None, chunk_size=None,
              exact=False, progress=None, scan=None, **params):
    return _json.loads(_thin_file(str(input), str(output),
                                  _job(threads, memory, temp, report, chunk_size, exact, progress, scan),
                                  **params))


def project_file(cloud, queries, output, *, direction=None, memory=None, threads=None, temp=None,
                 report=None, chunk_size=None, exact=False, progress=None, scan=None, **params):
    return _json.loads(_project_file(str(cloud), str(queries), str(output),
                                     None if direction is None else [float(v) for v in direction],
                                     _job(threads, memory, temp, report, chunk_size, exact, progress, scan),
                                     **params))


def normals_file(input, output, *, memory=None, threads=None, report=None, chunk_size=None, exact=False,
                 progress=None, scan=None, **params):
    return _json.loads(_normals_file(str(input), str(output),
                                     _job(threads, memory, None, report, chunk_size, exact, progress, scan),
                                     **params))


def translate_file(input, output, *, threads=None, report=None, chunk_size=None, progress=None, scan=None):
    """translate_file(input, output, ...) -> dict: the file converted to the format the output's
    extension names, every attribute the target holds kept (the report's attributes_dropped names
    the others), as `lsproj translate`."""
    return _json.loads(_translate_file(str(input), str(output),
                                       _job(threads, None, None, report, chunk_size, False, progress, scan)))


thin_file.__doc__ = _thin_file.__doc__.replace("thin_file(input, output, **options)",
                                               "thin_file(input, output, *, memory=None, threads=None, temp=None, "
                                               "report=None, chunk_size=None, exact=False, progress=None, scan=None, "
                                               "**params)")
project_file.__doc__ = ("project_file(cloud, queries, output, *, direction=None, ...) -> dict: project_file "
                        "as `lsproj project`, with thin_file's job options and parameters.")
normals_file.__doc__ = ("normals_file(input, output, ...) -> dict: oriented normals added to every point, "
                        "as `lsproj normals`, with thin_file's job options and parameters.")
