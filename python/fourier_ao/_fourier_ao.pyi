"""Type stubs of the compiled module (the docstrings at run time carry the units)."""

from typing import Literal, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str
MAX_LENSLETS: int
MAX_WINDOW: int
MAX_PIXELS_PER_LENSLET: int
MAX_ITERATIONS: int

_Floats = npt.ArrayLike
_F64 = npt.NDArray[np.float64]

class FourierReconstructor:
    def __init__(
        self,
        valid: npt.ArrayLike,
        pitch_m: float = 0.2,
        window: Union[int, Literal["auto"], None] = None,
        extension: Literal["gerchberg", "hudgin", "edge", "none"] = "gerchberg",
        iterations: Union[int, Literal["auto"], None] = None,
        iterate: Literal["complex", "real"] = "complex",
        periodic: Optional[bool] = None,
        filter: Literal["rigaut", "hudgin", "modified-hudgin", "fried", "antialias"] = "rigaut",
        pixels_per_lenslet: int = 6,
        waffle_filter: bool = False,
        precision: Literal["f64", "f32"] = "f64",
        gamma: Optional[float] = None,
        noise_var: Optional[float] = None,
        r0_m: Optional[float] = None,
        outer_scale_m: float = 30.0,
        preset: Literal["closed-loop", "single-frame"] = "closed-loop",
        tip_tilt: Optional[bool] = None,
        tolerance: float = 1e-2,
        max_iterations: int = 100,
        pyramid_modulation: Optional[float] = None,
        pyramid_eta: float = 1.0,
        pyramid_model: Literal["closed-form", "oomao-1d", "gradient"] = "closed-form",
    ) -> None: ...
    @property
    def n_lenslets(self) -> int: ...
    @property
    def n_valid(self) -> int: ...
    @property
    def grid_n(self) -> int: ...
    @property
    def window(self) -> int: ...
    @property
    def pupil_side(self) -> int: ...
    @property
    def precision(self) -> Literal["f64", "f32"]: ...
    @property
    def preset(self) -> Literal["closed-loop", "single-frame"]: ...
    @property
    def extension(self) -> str: ...
    @property
    def tip_tilt(self) -> bool: ...
    @property
    def last_iterations(self) -> int: ...
    def reconstruct(self, sx: _Floats, sy: _Floats) -> _F64: ...
    def reconstruct_grid(self, sx: _Floats, sy: _Floats) -> _F64: ...
    def reconstruct_points(self, sx: _Floats, sy: _Floats) -> npt.NDArray[np.floating]: ...
    def reconstruct_into(
        self,
        sx: _Floats,
        sy: _Floats,
        out: npt.NDArray[np.floating],
        what: Literal["pupil", "grid", "points"] = "pupil",
    ) -> npt.NDArray[np.floating]: ...
    def commands(
        self,
        sx: _Floats,
        sy: _Floats,
        dm: FriedDm,
        projection: Literal["fourier-least-squares", "deconvolution", "least-squares"] = "fourier-least-squares",
        out: Optional[_F64] = None,
    ) -> _F64: ...
    def native_us(
        self,
        sx: _Floats,
        sy: _Floats,
        frames: int = 300,
        what: Literal["points", "grid", "pupil"] = "points",
    ) -> float: ...

class FriedDm:
    def __init__(
        self,
        valid: npt.ArrayLike,
        coupling: float = 0.35,
        pixels_per_lenslet: int = 6,
        pitch_m: float = 0.2,
        rule: Literal["radius", "corners"] = "radius",
        obstruction: float = 0.0,
        pupil: Optional[_Floats] = None,
    ) -> None: ...
    @property
    def n_side(self) -> int: ...
    @property
    def n_valid(self) -> int: ...
    @property
    def coupling(self) -> float: ...
    @property
    def valid_actuators(self) -> npt.NDArray[np.bool_]: ...
    def surface(self, commands: _Floats) -> _F64: ...
    def fit(self, phase: _Floats) -> _F64: ...

class CalibratedMvm:
    def __init__(
        self,
        interaction_matrix: _Floats,
        threshold: float = 1.0 / 30.0,
        drop: Optional[int] = None,
    ) -> None: ...
    @property
    def singular_values(self) -> _F64: ...
    @property
    def kept(self) -> int: ...
    @property
    def command_matrix(self) -> _F64: ...
    def commands(self, slopes: _Floats, out: Optional[_F64] = None) -> _F64: ...
