# Type stubs of the lsproj package (the module's docstrings say what each parameter does).
from os import PathLike
from typing import Any, Callable, Literal, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

Points = npt.NDArray[np.floating[Any]]  # (N, 3) float64 or float32
Path = Union[str, PathLike[str]]
Progress = Callable[[str, int, int], object]
Size = Union[int, str]  # bytes, or "4G", "512M", ...

class FormatError(ValueError): ...

class Index:
    def __init__(self, xyz: Points, *, threads: Optional[int] = ...) -> None: ...
    def __len__(self) -> int: ...

class Attributes(dict[str, npt.NDArray[Any]]):
    layout: object
    def __init__(self, columns: Any = ..., layout: object = ...) -> None: ...


def thin(xyz: Points, *, threads: Optional[int] = ..., fit: Optional[Literal["quadric", "mean"]] = ...,
         fit_scales: Optional[int] = ..., normal_weights: Union[bool, Literal["on", "off"], None] = ...,
         scale: Union[float, Literal["auto"], None] = ..., scale_factor: Optional[float] = ...,
         eps: Optional[float] = ..., max_iters: Optional[int] = ..., min_support: Optional[int] = ...,
         preset: Optional[Literal["paper"]] = ...) -> npt.NDArray[np.float64]: ...
@overload
def project(cloud: Union[Points, Index], queries: Points, *, direction: Optional[Sequence[float]] = ...,
            info: Literal[False] = ..., threads: Optional[int] = ..., **params: Any) -> npt.NDArray[np.float64]: ...
@overload
def project(cloud: Union[Points, Index], queries: Points, *, direction: Optional[Sequence[float]] = ...,
            info: Literal[True], threads: Optional[int] = ...,
            **params: Any) -> Tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[Any]]]: ...
def normals(xyz: Points, *, method: Literal["fit", "pca", "projection"] = ..., orient: Literal["mst", "none"] = ...,
            neighbours: int = ..., threads: Optional[int] = ..., **params: Any) -> npt.NDArray[np.float64]: ...
def fit_surface(xyz: Points, boundary: Points, *, corners: Optional[Sequence[int]] = ..., degree: int = ...,
                control: Optional[Tuple[int, int]] = ..., smoothing: float = ..., max_distance: float = ...,
                corrections: int = ..., threads: Optional[int] = ..., **params: Any) -> dict[str, Any]: ...
def read(path: Path, *, scan: Optional[int] = ...) -> Tuple[npt.NDArray[np.float64], Attributes]: ...
def write(path: Path, xyz: Points, attrs: Optional[Mapping[str, npt.NDArray[Any]]] = ...) -> None: ...
def thin_file(input: Path, output: Path, *, memory: Optional[Size] = ..., threads: Optional[int] = ...,
              temp: Optional[Path] = ..., report: Optional[Path] = ..., chunk_size: Optional[int] = ...,
              exact: bool = ..., progress: Optional[Progress] = ..., scan: Optional[int] = ...,
              **params: Any) -> dict[str, Any]: ...
def project_file(cloud: Path, queries: Path, output: Path, *, direction: Optional[Sequence[float]] = ...,
                 memory: Optional[Size] = ..., threads: Optional[int] = ..., temp: Optional[Path] = ...,
                 report: Optional[Path] = ..., chunk_size: Optional[int] = ..., exact: bool = ...,
                 progress: Optional[Progress] = ..., scan: Optional[int] = ..., **params: Any) -> dict[str, Any]: ...
def normals_file(input: Path, output: Path, *, memory: Optional[Size] = ..., threads: Optional[int] = ...,
                 report: Optional[Path] = ..., chunk_size: Optional[int] = ..., exact: bool = ...,
                 progress: Optional[Progress] = ..., scan: Optional[int] = ..., **params: Any) -> dict[str, Any]: ...
def translate_file(input: Path, output: Path, *, threads: Optional[int] = ..., report: Optional[Path] = ...,
                   chunk_size: Optional[int] = ..., progress: Optional[Progress] = ...,
                   scan: Optional[int] = ...) -> dict[str, Any]: ...
