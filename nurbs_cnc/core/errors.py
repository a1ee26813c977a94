"""Errors the core raises. Messages name the offending item (which point, which parameter) and
the accepted range, so a node can answer a request with them verbatim and keep serving."""


class NurbsCncError(Exception):
    """Base of every error the project raises on purpose."""


class InputError(NurbsCncError, ValueError):
    """Bad input: wrong shape, NaN/inf, out of range, inconsistent sizes."""


class DomainError(InputError):
    """A curve parameter (or displacement, or time) outside the domain it is defined on."""


class ConvergenceError(NurbsCncError):
    """An iterative method stopped before meeting its tolerance.

    ``best`` carries the best result reached (e.g. the fit and its errors) where there is one.
    """

    def __init__(self, message: str, best=None):
        super().__init__(message)
        self.best = best


class LimitError(NurbsCncError):
    """A motion that would leave a stroke or exceed a drive limit."""
