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

r"""The robot's modes from a recording: free decay after each move, fitted per axis.

Input: a rosbag2 bag with the platform's acceleration as ``geometry_msgs/AccelStamped``
or ``sensor_msgs/Imu`` (linear acceleration; the topic is found by type, or given), and
the moves as ``trajectory_msgs/JointTrajectory`` messages (each starts at its receipt
and lasts its last ``time_from_start``). Without trajectories the moves are found in the
acceleration itself (where its dynamic part exceeds a tenth of its peak).

- **Sensor frame.** What the sensor reads at rest (the median outside the moves) is
  removed: gravity, as every real accelerometer and IMU driver reports it, and any
  constant offset. Its direction is the vertical (the sensor may be turned, tilted or
  upside down); a reading at rest of about 0 (gravity already removed, as the simulator's)
  means the sensor's z axis is vertical. Anything else (neither about g nor about 0) is
  refused unless the vertical is given (``vertical``, in the sensor frame).
- **Axes.** Vertical as above. Horizontal, "along the move", is the principal direction
  of the acceleration perpendicular to it during the move (the move's own direction for a
  straight pick-and-place; its sign does not matter).
- **Fit.** After the move ends the platform rings freely. Over the decay, each axis is
  fitted with one damped mode, :math:`y(t) = e^{-\sigma t}(a\cos\omega_d t +
  b\sin\omega_d t) + c`, by variable projection: for each (sigma, omega_d) the amplitudes
  are linear least squares, and (sigma, omega_d) are found by ``scipy.optimize.
  least_squares`` from the spectral peak. Then f = sqrt(sigma^2 + omega_d^2) / 2 pi and
  zeta = sigma / (2 pi f). The window is the 8 time constants after the move (at most what
  the bag has), sampled as recorded (at least 4 samples per period of the mode are
  needed: an accelerometer at 100 Hz cannot see a 60 Hz mode).
- **Fit quality**: the fraction of the window's variance the mode explains (R^2), and the
  ratio of the mode's initial amplitude to the rms of what is left (SNR). A window whose
  ringing is not above the noise (SNR below ``MIN_SNR``) or poorly explained (R^2 below
  ``MIN_R2``) is refused, with the numbers, rather than guessed.

Several moves give one fit each; the result per axis is the median, with the spread.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
import sys
from typing import Optional

from bspline_pnp.common.errors import BsplinePnpError, InvalidRequestError
import numpy as np
from scipy.optimize import least_squares

#: Accepted acceleration message types (the linear part is used).
ACCELERATION_TYPES = ('geometry_msgs/msg/AccelStamped', 'sensor_msgs/msg/Imu')
TRAJECTORY_TYPE = 'trajectory_msgs/msg/JointTrajectory'
MIN_SNR = 8.0
MIN_R2 = 0.8
#: Time constants 1 / (zeta omega) of decay fitted after a move (at most the bag's).
DECAY_SPAN = 8.0
#: A move found in the signal alone: peak over median magnitude, and shortest duration [s].
MOVE_CONTRAST = 10.0
MIN_MOVE = 0.02
#: Found in the signal alone: the low-pass that leaves the moves and takes the ringing out
#: [Hz] (4th order, forwards and backwards: 1.5e-5 in power at 12 Hz), and the longest
#: pause within one move [s].
MOVE_CUTOFF = 6.0
MOVE_GAP = 0.05
#: Lowest and highest frequency searched [Hz].
BAND = (2.0, 400.0)
#: Standard gravity [m/s^2], and how far a reading at rest may be from it (or from 0), as
#: a fraction of it, to be taken for gravity (or for none).
GRAVITY = 9.80665
GRAVITY_TOLERANCE = 0.15


class IdentificationError(BsplinePnpError):
    """A bag from which no mode can be fitted (no move, too little vibration, too slow)."""


@dataclass(frozen=True)
class ModeFit:
    """One axis' mode from one move's decay.

    Attributes:
        axis: 'horizontal' or 'vertical'.
        frequency: Natural frequency [Hz].
        damping: Damping ratio.
        amplitude: Initial amplitude of the ringing [m/s^2].
        r2: Fraction of the window's variance explained.
        snr: Initial amplitude over the rms of the residual.
        start: Start of the decay window [s] from the bag's first message.
    """

    axis: str
    frequency: float
    damping: float
    amplitude: float
    r2: float
    snr: float
    start: float


def read_bag(path: str, topic: Optional[str] = None) -> dict:
    """Read the acceleration (t [s], (N, 3)) and the moves [(start, duration)] of a bag.

    A bag cut short (its recorder killed) is read as far as it is readable, and what was
    lost is said on stderr in one line (``bag.read_messages``).
    """
    from bspline_pnp.ros.bag import read_messages
    from bspline_pnp.ros.conversions import deserialize
    if not os.path.isdir(path):
        raise InvalidRequestError('bag', path, 'an existing bag folder')
    contents = read_messages(path)
    if contents.note:
        print(f'{path}: {contents.note}', file=sys.stderr)
    kinds = contents.topics
    if topic is None:
        candidates = [t for t, k in kinds.items() if k in ACCELERATION_TYPES]
        if not candidates:
            raise IdentificationError(f'{path}: no acceleration topic (types '
                                      f'{", ".join(ACCELERATION_TYPES)}); topics: '
                                      f'{sorted(kinds)}')
        topic = sorted(candidates)[0]
    elif kinds.get(topic) not in ACCELERATION_TYPES:
        raise InvalidRequestError('--topic', topic, f'a topic of type '
                                  f'{" or ".join(ACCELERATION_TYPES)} in {sorted(kinds)}')
    times, values, moves = [], [], []
    for name, msgtype, timestamp, raw in contents.messages:
        if name != topic and msgtype != TRAJECTORY_TYPE:
            continue
        message = deserialize(raw, msgtype)
        if msgtype == TRAJECTORY_TYPE:
            if message.points:
                last = message.points[-1].time_from_start
                moves.append((timestamp * 1e-9, last.sec + last.nanosec * 1e-9))
            continue
        linear = (message.accel.linear if msgtype.endswith('AccelStamped')
                  else message.linear_acceleration)
        stamp = message.header.stamp
        times.append(stamp.sec + stamp.nanosec * 1e-9 if stamp.sec or stamp.nanosec
                     else timestamp * 1e-9)
        values.append((linear.x, linear.y, linear.z))
    if len(times) < 16:
        raise IdentificationError(f'{path}: {len(times)} acceleration messages on {topic}; '
                                  'a decay needs many more')
    t = np.asarray(times)
    order = np.argsort(t, kind='stable')
    origin = t[order][0]
    return {'topic': topic, 't': t[order] - origin, 'acceleration': np.asarray(values)[order],
            'moves': [(s - origin, d) for s, d in sorted(moves)]}


def _moves_from_signal(t: np.ndarray, dynamic: np.ndarray) -> list:
    """Find the moves in the dynamic acceleration itself (a bag without trajectories).

    A move is a pulse slower than any mode the product is for (``BAND``'s lower end and
    up: ``MOVE_CUTOFF`` below), the ringing after it is not: low-passed, the moves are
    where the magnitude exceeds a tenth of its peak, runs closer than ``MOVE_GAP`` taken
    together (the acceleration passes through 0 within a move). Only where the peak is at
    least MOVE_CONTRAST times the median magnitude, and lasting MIN_MOVE.
    """
    from scipy.signal import butter, sosfiltfilt
    rate = 1.0 / float(np.median(np.diff(t)))
    slow = dynamic
    if rate > 4.0 * MOVE_CUTOFF and len(t) > 64:
        slow = sosfiltfilt(butter(4, MOVE_CUTOFF, fs=rate, output='sos'), dynamic, axis=0)
    magnitude = np.linalg.norm(slow, axis=1)
    if magnitude.max() < MOVE_CONTRAST * np.median(magnitude):
        return []
    busy = np.flatnonzero(magnitude > 0.1 * magnitude.max())
    moves = []
    first = busy[0]
    for previous, index in zip(busy, [*busy[1:], None]):
        if index is not None and t[index] - t[previous] < MOVE_GAP:
            continue
        if t[previous] - t[first] >= MIN_MOVE:
            moves.append((float(t[first]), float(t[previous] - t[first])))
        first = index
    return moves


def at_rest(t: np.ndarray, acceleration: np.ndarray, moves: list) -> tuple:
    """Return what the sensor reads at rest (3,) and the vertical (3,), in its frame.

    Raises:
        IdentificationError: A reading at rest that is neither about g nor about 0.
    """
    quiet = np.ones(len(t), dtype=bool)
    for start, duration in moves:
        quiet &= ~((t >= start) & (t <= start + duration))
    if not moves:  # the samples near the median: away from the moves' peaks
        distance = np.linalg.norm(acceleration - np.median(acceleration, axis=0), axis=1)
        quiet = distance <= 3.0 * np.median(distance)
    static = np.median(acceleration[quiet], axis=0) if quiet.any() else np.zeros(3)
    size = float(np.linalg.norm(static))
    if abs(size - GRAVITY) <= GRAVITY_TOLERANCE * GRAVITY:
        return static, static / size
    if size <= GRAVITY_TOLERANCE * GRAVITY:
        return static, np.array([0.0, 0.0, 1.0])
    raise IdentificationError(
        f'the sensor reads {size:.3g} m/s^2 at rest ({", ".join(f"{v:.3g}" for v in static)}'
        f'): neither gravity ({GRAVITY:.4g} +- {GRAVITY_TOLERANCE:.0%}) nor none, so the '
        'vertical is unknown; give it (--vertical X Y Z, in the sensor frame)')


def horizontal_direction(t: np.ndarray, acceleration: np.ndarray, start: float,
                         duration: float, vertical=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Return the principal direction (3,) of the acceleration perpendicular to vertical."""
    up = np.asarray(vertical, dtype=float)
    during = (t >= start) & (t <= start + duration)
    across = acceleration[during] - np.outer(acceleration[during] @ up, up)
    if len(across) < 3:
        raise IdentificationError(f'the move at {start:.3f} s has {len(across)} '
                                  'acceleration samples')
    _, _, vt = np.linalg.svd(across - across.mean(axis=0), full_matrices=False)
    direction = vt[0] - (vt[0] @ up) * up
    return direction / np.linalg.norm(direction)


def fit_decay(t: np.ndarray, y: np.ndarray, axis: str, start: float,
              check: bool = True) -> ModeFit:
    """Fit one damped mode to a free decay y(t) (t from the start of the decay).

    With ``check`` a fit below MIN_SNR or MIN_R2 raises IdentificationError.
    """
    dt = float(np.median(np.diff(t)))
    if len(t) < 32:
        raise IdentificationError(f'{axis}: {len(t)} samples of decay after the move at '
                                  f'{start:.3f} s; at least 32 are needed')
    centred = y - y.mean()
    count = 1 << int(math.ceil(math.log2(len(t) * 8)))
    spectrum = np.abs(np.fft.rfft(centred * np.hanning(len(t)), count))
    frequencies = np.fft.rfftfreq(count, dt)
    band = (frequencies >= BAND[0]) & (frequencies <= min(BAND[1], 0.25 / dt))
    if not np.any(band):
        raise IdentificationError(f'{axis}: the decay is sampled at {1 / dt:.0f} Hz, too '
                                  'slowly for a mode')
    peak = int(np.flatnonzero(band)[np.argmax(spectrum[band])])
    omega = 2.0 * math.pi * frequencies[peak]

    def basis(params):
        sigma, omega_d = params
        envelope = np.exp(-sigma * t)
        return np.column_stack([envelope * np.cos(omega_d * t),
                                envelope * np.sin(omega_d * t), np.ones_like(t)])

    def residual(params):
        matrix = basis(params)
        coefficients, *_ = np.linalg.lstsq(matrix, y, rcond=None)
        return matrix @ coefficients - y

    best = None
    for zeta in (0.01, 0.03, 0.1):
        guess = np.array([zeta * omega, omega])
        fit = least_squares(residual, guess, bounds=([0.0, 0.5 * omega], [np.inf, 2.0 * omega]),
                            x_scale=[max(omega * 0.03, 1.0), omega * 0.01])
        if best is None or fit.cost < best.cost:
            best = fit
    sigma, omega_d = best.x
    matrix = basis(best.x)
    coefficients, *_ = np.linalg.lstsq(matrix, y, rcond=None)
    left = y - matrix @ coefficients
    total = float(np.sum(centred ** 2))
    r2 = 1.0 - float(np.sum(left ** 2)) / total if total > 0.0 else 0.0
    amplitude = float(math.hypot(coefficients[0], coefficients[1]))
    noise = float(np.sqrt(np.mean(left ** 2)))
    snr = amplitude / noise if noise > 0.0 else math.inf
    natural = math.hypot(sigma, omega_d)
    if check and (snr < MIN_SNR or r2 < MIN_R2):
        raise IdentificationError(
            f'{axis}: too little residual vibration to fit after the move at {start:.3f} s '
            f'(ringing {amplitude:.3g} m/s^2 against {noise:.3g} m/s^2 rms left, SNR '
            f'{snr:.3g} < {MIN_SNR:g} or R^2 {r2:.3g} < {MIN_R2:g})')
    return ModeFit(axis, natural / (2.0 * math.pi), sigma / natural, amplitude, r2, snr, start)


def identify(path: str, topic: Optional[str] = None, vertical=None) -> dict:
    """Fit the horizontal and vertical modes from the moves in a bag.

    Returns:
        ``{"modes": [{"axis", "frequency", "damping", "fit_quality": {"r2", "snr"},
        "moves", "frequency_spread", "damping_spread"}], "topic", "moves", "fits"}``.

    ``vertical``: the vertical (3,) in the sensor frame, if the reading at rest does not
    give it (``at_rest``).

    Raises:
        IdentificationError: No move, a vertical that cannot be found, or no axis with
            enough ringing to fit (the numbers are in the message).
    """
    data = read_bag(path, topic)
    t, acceleration = data['t'], data['acceleration']
    static, up = at_rest(t, acceleration, data['moves']) if vertical is None else (
        None, _unit(vertical))
    if static is None:  # the vertical given: what it reads at rest is still removed
        static = np.median(acceleration, axis=0)
    dynamic = acceleration - static
    moves = data['moves'] or _moves_from_signal(t, dynamic)
    if not moves:
        raise IdentificationError(f'{path}: no move found (no {TRAJECTORY_TYPE} and no '
                                  'acceleration well above its level at rest)')
    fits, refusals = [], []
    for k, (start, duration) in enumerate(moves):
        end = start + duration
        following = moves[k + 1][0] if k + 1 < len(moves) else t[-1] + 1.0
        direction = horizontal_direction(t, dynamic, start, duration, up)
        for axis, signal in (('horizontal', dynamic @ direction), ('vertical', dynamic @ up)):
            window = (t >= end) & (t < following)
            if np.count_nonzero(window) < 32:
                refusals.append(f'{axis}: no decay recorded after the move at {start:.3f} s')
                continue
            try:
                # First up to where the ringing sinks into the noise (the rms of the last
                # quarter of what follows), then twice over DECAY_SPAN time constants of
                # the fit before (at least 10 periods).
                tail = signal[window][-max(8, np.count_nonzero(window) // 4):]
                noise = float(np.std(tail))
                loud = np.flatnonzero(np.abs(signal[window] - np.mean(tail)) > 4.0 * noise)
                cut = t[window][loud[-1]] if loud.size else following
                span = max(cut - end, 32 * float(np.median(np.diff(t))))
                fit = None
                for last in (False, False, True):
                    if fit is not None:
                        span = max(DECAY_SPAN / max(fit.damping * 2 * math.pi * fit.frequency,
                                                    1e-9), 10.0 / fit.frequency)
                    window = (t >= end) & (t < min(end + span, following))
                    fit = fit_decay(t[window] - end, signal[window], axis, end, check=last)
                fits.append(fit)
            except IdentificationError as error:
                refusals.append(str(error))
    modes = []
    for axis in ('horizontal', 'vertical'):
        mine = [f for f in fits if f.axis == axis]
        if not mine:
            continue
        frequency = np.array([f.frequency for f in mine])
        damping = np.array([f.damping for f in mine])
        modes.append({'axis': axis, 'frequency': float(np.median(frequency)),
                      'damping': float(np.median(damping)),
                      'fit_quality': {'r2': float(min(f.r2 for f in mine)),
                                      'snr': float(min(f.snr for f in mine))},
                      'moves': len(mine),
                      'frequency_spread': float(np.ptp(frequency)),
                      'damping_spread': float(np.ptp(damping))})
    if not modes:
        raise IdentificationError(f'{path}: no mode could be fitted: ' + '; '.join(refusals))
    return {'modes': modes, 'topic': data['topic'], 'moves': len(moves),
            'refused': refusals, 'fits': [vars(f) for f in fits]}


def _unit(vector) -> np.ndarray:
    """Return a given direction as a unit vector (InvalidRequestError if it has none)."""
    values = np.asarray(vector, dtype=float).reshape(-1)
    size = float(np.linalg.norm(values)) if values.shape == (3,) else 0.0
    if not (math.isfinite(size) and size > 0.0):
        raise InvalidRequestError('vertical', list(values), 'three finite numbers, not all 0')
    return values / size


def write_robot(robot_file: str, modes: list, out: str) -> str:
    """Write a copy of a robot file whose ``modes:`` are the identified ones; return out."""
    from bspline_pnp.robots.config import load_robot, robot_file as resolve
    source = resolve(robot_file)
    with open(source, encoding='utf-8') as handle:
        lines = handle.read().splitlines()
    kept, skipping = [], False
    for line in lines:
        if line.startswith('modes:'):
            skipping = True
            continue
        if skipping and (line.startswith(' ') or line.startswith('-')):
            continue
        skipping = False
        kept.append(line)
    kept.append('# identified by bspline-pnp identify')
    kept.append('modes:')
    for mode in modes:
        kept.append(f'  - {{axis: {mode["axis"]}, frequency: {mode["frequency"]:.6g}, '
                    f'damping: {mode["damping"]:.6g}}}')
    text = '\n'.join(kept) + '\n'
    directory = os.path.dirname(os.path.abspath(source))
    urdf_line = [line for line in kept if line.startswith('urdf:')]
    if urdf_line:  # a relative URDF path must still resolve from the copy's folder
        name = urdf_line[0].split(':', 1)[1].split('#')[0].strip()
        if not os.path.isabs(name) and os.path.exists(os.path.join(directory, name)):
            text = text.replace(urdf_line[0], f'urdf: {os.path.join(directory, name)}')
    with open(out, 'w', encoding='utf-8') as handle:
        handle.write(text)
    load_robot(out)  # the copy must load, with its new modes
    return out
