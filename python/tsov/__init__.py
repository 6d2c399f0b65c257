"""tsov: nonlinear model predictive control compiled from a model spec.

Two fronts:

* ``tsov.Controller(name)`` runs a generated controller compiled into this package (the
  static-dimension, allocation-free Rust solver; ``tsov.models()`` lists them):
  ``step(state) -> (u, info)``, ``set_target``, ``set_param``, ``set_mode``, ``reset``,
  ``settings`` / ``set_settings``.
* ``tsov.Estimator(name)`` runs a generated extended Kalman filter compiled into this
  package (``tsov.estimators()`` lists them): ``predict(u)``, ``update(z)`` (ValueError on a
  rejected measurement), ``state``, ``covariance``.
* ``tsov.check(path)``, ``tsov.solve(path, state, ...)`` and ``tsov.simulate(path, ...)``
  take any spec file through the interpreter and the reference solver (dual-number
  Jacobians, clarabel QPs).

Arrays are float64 numpy arrays, results plain dicts. A spec that does not parse or
validate raises :class:`SpecError` with its file, line and column.
"""

from __future__ import annotations


class SpecError(ValueError):
    """A spec that does not parse or validate.

    ``str(e)`` is the compiler's message, ``file:line:column: error: message`` followed by
    the offending source line; the parts are attributes.
    """

    def __init__(self, message: str, file: str, line: int, column: int, text: str | None = None):
        super().__init__(text if text is not None else f"{file}:{line}:{column}: error: {message}")
        #: What is wrong, in one sentence.
        self.message = message
        #: The spec file (as given, or the included file the error is in).
        self.file = file
        #: 1-based line (0 when the file could not be read).
        self.line = line
        #: 1-based column, in characters.
        self.column = column


from ._native import (  # noqa: E402  (SpecError must exist before the module raises it)
    Controller,
    Estimator,
    __version__,
    check,
    estimators,
    models,
    setting_names,
    simulate,
    solve,
)

__all__ = [
    "Controller",
    "Estimator",
    "SpecError",
    "__version__",
    "check",
    "estimators",
    "models",
    "setting_names",
    "simulate",
    "solve",
]
