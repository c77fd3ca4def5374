# Copyright 2026 The bspline_pnp Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Typed errors of bspline_pnp.

Every error raised on purpose by the package derives from :class:`BsplinePnpError`
and carries the numbers that explain it, so that a service can report them and a
caller can react to them without parsing the message.
"""

from __future__ import annotations

import math
import reprlib
from typing import Any, Optional, Sequence


#: Longest value an error message prints.
MAX_VALUE_TEXT = 200
_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxtuple, _SHORT.maxdict = 3, 12, 12, 12
_SHORT.maxstring, _SHORT.maxother = MAX_VALUE_TEXT, MAX_VALUE_TEXT


def short_repr(value: Any) -> str:
    """Return the repr of a value for a message, bounded in depth, breadth and length.

    A plain repr walks the whole value, which for a value built of shared references (a
    YAML alias bomb) is 10^9 elements.
    """
    text = _SHORT.repr(value)
    return text if len(text) <= MAX_VALUE_TEXT else text[:MAX_VALUE_TEXT - 3] + '...'


class BsplinePnpError(Exception):
    """Base class of every error raised on purpose by bspline_pnp."""


class InvalidRequestError(BsplinePnpError, ValueError):
    """A request value is not finite or lies outside its allowed range.

    Attributes:
        name: Name of the offending value.
        value: The value received.
        allowed: Human-readable allowed range, for example ``'(0, 1)'``.
    """

    def __init__(self, name: str, value: Any, allowed: str, detail: str = ''):
        """Record the value, its name and the allowed range."""
        self.name = name
        self.value = value
        self.allowed = allowed
        message = f'{name} = {short_repr(value)} is outside the allowed range {allowed}'
        if detail:
            message += f': {detail}'
        super().__init__(message)


class DomainError(InvalidRequestError):
    """lambda lies outside the domain of a look-up table.

    Attributes:
        lambda_min: Lower end of the table's domain.
        lambda_max: Upper end of the table's domain.
    """

    def __init__(self, value: float, lambda_min: float, lambda_max: float, source: str,
                 move: str = ''):
        """Record lambda and the domain of the table it fell outside of (move: what has it)."""
        self.lambda_min = lambda_min
        self.lambda_max = lambda_max
        super().__init__(
            'lambda', value, f'[{lambda_min:g}, {lambda_max:g}]',
            (f'{move} has lambda = 0; ' if move else '')
            + f'the look-up table {source} covers only that range; either generate a table '
            'over a wider range (bspline-pnp lut --lambda-max) and set it as the table, or '
            "let lambda outside the table be optimized online (out_of_domain: 'optimize')")


class ConfigurationError(BsplinePnpError, ValueError):
    """A configuration file or entry is malformed or out of range.

    Attributes:
        file: Path of the configuration file (or ``'<memory>'``).
        key: Dotted key of the offending entry.
        value: The value found.
        allowed: Allowed range or form.
    """

    def __init__(self, file: str, key: str, value: Any, allowed: str):
        """Record where the bad entry is and what would be allowed."""
        self.file = file
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f'{file}: {key} = {short_repr(value)} is invalid; allowed: {allowed}')


def require_finite(name: str, value: Any, allowed: str = 'finite real numbers') -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InvalidRequestError(name, value, allowed) from None
    if not math.isfinite(number):
        raise InvalidRequestError(name, value, allowed)
    return number


def require_open_unit(name: str, value: Any) -> float:
    """Return ``value`` if it is finite and in the open interval (0, 1)."""
    number = require_finite(name, value, '(0, 1)')
    if not 0.0 < number < 1.0:
        raise InvalidRequestError(name, value, '(0, 1)')
    return number


def require_positive(name: str, value: Any) -> float:
    """Return ``value`` if it is finite and strictly positive."""
    number = require_finite(name, value, '(0, inf), finite')
    if not number > 0.0:
        raise InvalidRequestError(name, value, '(0, inf), finite')
    return number


class RobotError(BsplinePnpError):
    """A Cartesian motion the robot cannot perform, found at one sample.

    Attributes:
        t: Time of the offending sample from the start of the move [s], or None
            for a single pose.
    """

    def __init__(self, message: str, t: Optional[float]):
        """Prefix the message with the sample time where there is one."""
        self.t = t
        super().__init__(message if t is None else f't = {t:.6g} s: {message}')


class UnreachableError(RobotError):
    """A pose lies outside the workspace.

    Attributes:
        position: The pose's position [m], shape (3,).
        reason: What makes it unreachable, with the numbers.
    """

    def __init__(self, position: Sequence[float], reason: str, t: Optional[float] = None):
        """Record the position and why it cannot be reached."""
        self.position = tuple(float(x) for x in position)
        self.reason = reason
        text = ', '.join(f'{x:.6g}' for x in self.position)
        super().__init__(f'pose at ({text}) m is unreachable: {reason}', t)


class SingularityError(RobotError):
    """A pose is closer to a singularity than the configured threshold.

    Attributes:
        measure: Singularity measure at the pose (0 is singular, 1 is best).
        threshold: Smallest allowed measure.
    """

    def __init__(self, measure: float, threshold: float, kind: str, t: Optional[float] = None):
        """Record how close to which singularity the pose is."""
        self.measure = measure
        self.threshold = threshold
        self.kind = kind
        super().__init__(f'{kind} singularity: measure {measure:.4g} is below the threshold '
                         f'{threshold:.4g} (allowed range [{threshold:.4g}, 1])', t)


class IKConvergenceError(RobotError):
    """The numerical inverse kinematics did not converge.

    Attributes:
        residual: Pose error left after the last iteration [m or rad].
        tolerance: Pose error accepted.
        iterations: Iterations made.
        position: The target position [m], shape (3,), or None.
    """

    def __init__(self, residual: float, tolerance: float, iterations: int,
                 t: Optional[float] = None, position: Optional[Sequence[float]] = None):
        """Record how far from the target the solver stopped."""
        self.residual = residual
        self.tolerance = tolerance
        self.iterations = iterations
        self.position = None if position is None else tuple(float(x) for x in position)
        target = '' if position is None else ' for the target (' + ', '.join(
            f'{x:.6g}' for x in self.position) + ') m'
        super().__init__(f'inverse kinematics did not converge{target}: residual '
                         f'{residual:.3g} > tolerance {tolerance:.3g} after {iterations} '
                         'iterations (pose unreachable or too close to a singularity)', t)


class BranchFlipError(RobotError):
    """The joint solution jumped to another branch between two samples.

    Attributes:
        joint: Name of the joint that jumped.
        jump: Change of the joint position not explained by its velocity [rad or m].
        tolerance: Largest accepted unexplained change.
    """

    def __init__(self, joint: str, jump: float, tolerance: float, t: Optional[float] = None):
        """Record which joint jumped, and by how much."""
        self.joint = joint
        self.jump = jump
        self.tolerance = tolerance
        super().__init__(f'joint {joint} jumped by {jump:.4g} between samples, more than the '
                         f'{tolerance:.3g} its velocity explains (a branch flip)', t)


class JointLimitError(RobotError):
    """Joint samples exceed a limit; the worst one is named.

    Attributes:
        joint: Name of the joint.
        quantity: 'position', 'velocity', 'acceleration', 'jerk' or 'torque'.
        value: The worst value found (SI units), at time ``t``.
        limit: The limit, as text (a range for position, a bound otherwise).
        count: How many samples of this joint exceed this limit (None: not counted).
    """

    def __init__(self, joint: str, quantity: str, value: float, limit: str,
                 t: Optional[float] = None, count: Optional[int] = None):
        """Record which limit of which joint was exceeded, by what value, how often."""
        self.joint = joint
        self.quantity = quantity
        self.value = value
        self.limit = limit
        self.count = count
        message = f'joint {joint} {quantity} {value:.6g} exceeds its limit {limit}'
        if count is not None:
            message += f' (the worst of {count} samples over it)'
        super().__init__(message, t)


class RecordingError(BsplinePnpError):
    """A recording stopped before it was asked to (a full disk, an unwritable file).

    Attributes:
        reason: What failed, with the error of the system.
        bag: The bag folder; what was written before the failure stays readable.
    """

    def __init__(self, reason: str, bag: str):
        """Record why the recording into ``bag`` stopped."""
        self.reason = reason
        self.bag = bag
        super().__init__(f'the recording into {bag} stopped early: {reason}')
