"""The one exception hierarchy of locoman."""


class LocomanError(Exception):
    """Base of every error locoman raises on purpose (bad input, solver trouble, transport)."""


class ScenarioError(LocomanError):
    """A scenario file is malformed or inconsistent; the message names the file and the field."""


class ModeError(LocomanError):
    """A contact state, mode or sequence violates eq. (1)-(3) or the scenario's allowed contacts."""


class ModelError(LocomanError):
    """The robot or object model cannot be built (missing frame, joint, URDF)."""


class SolverError(LocomanError):
    """A solver could not be built or run (not the same as 'infeasible')."""


class DecodeError(LocomanError):
    """A wire message could not be decoded (bad msgpack, unknown type or version, bad field)."""


class TransportError(LocomanError):
    """The Zenoh session could not be opened or a key expression is invalid."""


class StoreError(LocomanError):
    """The database refused an operation (read-only query, unknown run, schema mismatch)."""


class TrajectoryError(LocomanError):
    """A trajectory file is unreadable or does not follow the .npz contract."""


class LeaseError(StoreError):
    """Another coordinator holds the database's lease, or this one lost it."""


class ConnectError(TransportError):
    """A worker gave up connecting to its coordinator after its retries."""


class ParameterError(LocomanError):
    """A run or coordinator parameter is out of its range (the message gives the range)."""


class MissingScenario(LocomanError):
    """A job named a scenario digest this worker does not hold (and carried no text)."""
