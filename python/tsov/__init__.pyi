"""Type stubs of the tsov package (see the module docstring of tsov/__init__.py)."""

from os import PathLike
from typing import Any, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "PathLike[str]"]
_Vector = Union[Sequence[float], npt.NDArray[np.float64]]
_Array = npt.NDArray[np.float64]

class SpecError(ValueError):
    """A spec that does not parse or validate."""

    message: str
    file: str
    line: int
    column: int
    def __init__(self, message: str, file: str, line: int, column: int, text: str | None = ...) -> None: ...

def models() -> list[str]:
    """The generated controllers compiled into this package, by model name."""

def setting_names() -> list[str]:
    """The names of the solver settings (``Controller.settings`` keys)."""

def check(path: _Path) -> dict[str, Any]:
    """Validates the spec at ``path`` and describes it (names, dimensions, horizon).

    Raises SpecError for a bad spec, FileNotFoundError/OSError for an unreadable file.
    """

def solve(
    spec_path: _Path,
    state: _Vector,
    target: _Vector | None = ...,
    params: Mapping[str, float] | None = ...,
    mode: str | None = ...,
    controller: str | None = ...,
    init: _Vector | None = ...,
) -> dict[str, Any]:
    """One OCP solve from ``state`` with the reference solver (as ``tsov solve --solver
    reference``): ``controls``, ``cost``, ``cost_parts``, ``status``, ``iterations``,
    ``qp_iterations``, ``trajectory`` (N+1, nx), ``outputs`` (N+1, ny), ``mode``."""

def simulate(
    spec_path: _Path,
    state: _Vector | None = ...,
    target: _Vector | None = ...,
    duration: float | None = ...,
    params: Mapping[str, float] | None = ...,
    controller: str | None = ...,
    plant_substeps: int | None = ...,
) -> dict[str, Any]:
    """Closed loop of the reference controller on the spec's own dynamics: ``t`` (K+1),
    ``x`` (K+1, nx), ``u`` (K, nu), ``cost``, ``iterations``, ``status``, ``mode``."""

class Controller:
    """A generated NMPC controller compiled into the package."""

    def __init__(self, name: str, controller: str | None = ..., settings: Mapping[str, Any] | None = ...) -> None: ...
    def step(self, state: _Vector) -> tuple[_Array, dict[str, Any]]:
        """One control period: the input (within the bounds) and what the solver did."""
    def set_target(self, *values: float | _Vector) -> None:
        """``set_target(x, y)`` or ``set_target([x, y])``."""
    def set_param(self, param: str | int, value: float) -> None:
        """Sets one parameter, by name or index, to a finite value."""
    @property
    def params(self) -> _Array: ...
    def set_mode(self, mode: str | int) -> None:
        """Forces a mode, by name or index."""
    @property
    def mode(self) -> str: ...
    def reset(self) -> None:
        """Initial mode and cold start; parameters and settings are kept."""
    @property
    def settings(self) -> dict[str, Any]: ...
    def set_settings(self, settings: Mapping[str, Any]) -> None:
        """Updates and validates the settings; nothing changes on an error."""
    def predicted_states(self) -> _Array:
        """x_0 .. x_N of the last solve, shape (N + 1, nx)."""
    def controls(self) -> _Array:
        """The free moves of the current solution, shape (Tc, nu)."""
    def dynamics(self, x: _Vector, u: _Vector, p: _Vector | None = ...) -> _Array:
        """The model's dynamics f(x, u, p)."""
    @property
    def name(self) -> str: ...
    @property
    def controller(self) -> str: ...
    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def np(self) -> int: ...
    @property
    def horizon(self) -> int: ...
    @property
    def tc(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def state_names(self) -> list[str]: ...
    @property
    def input_names(self) -> list[str]: ...
    @property
    def param_names(self) -> list[str]: ...
    @property
    def output_names(self) -> list[str]: ...
    @property
    def mode_names(self) -> list[str]: ...
    @property
    def controller_names(self) -> list[str]: ...
    @property
    def input_bounds(self) -> tuple[_Array, _Array]: ...

def estimators() -> list[str]:
    """The generated estimators compiled into this package."""

class Estimator:
    """A generated extended Kalman filter compiled into the package (see `estimators()`)."""

    def __init__(self, name: str) -> None: ...
    def predict(self, u: _Vector) -> None:
        """The time update over one period with `u` held."""
    def update(self, z: _Vector) -> dict[str, Any]:
        """The measurement update; ValueError on a NaN or a measurement the gate rejects."""
    def set_state(self, state: _Vector, std: _Vector) -> None:
        """Sets the estimate with the covariance diag(std**2)."""
    def set_param(self, param: str | int, value: float) -> None:
        """Sets one parameter by name or index."""
    def reset(self) -> None:
        """Back to x = 0, P = I, the default parameters and gate."""
    @property
    def state(self) -> _Array: ...
    @property
    def covariance(self) -> _Array: ...
    @property
    def params(self) -> _Array: ...
    @property
    def gate(self) -> float: ...
    @gate.setter
    def gate(self, value: float) -> None: ...
    @property
    def model(self) -> str: ...
    @property
    def dt(self) -> float: ...
    @property
    def state_names(self) -> list[str]: ...
    @property
    def input_names(self) -> list[str]: ...
    @property
    def param_names(self) -> list[str]: ...
    @property
    def measurement_names(self) -> list[str]: ...
