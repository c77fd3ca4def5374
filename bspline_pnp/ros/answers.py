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


"""Answers the middleware dropped, sent again (Fast DDS only).

A new client can send its request before the server's response writer has matched the
client's response reader (a service is two endpoints, discovered one by one). Fast DDS
then waits up to the writer's blocking time (100 ms), drops the answer, and rclpy only
warns ("failed to send response (timeout)"). Nothing was sent in that case, so sending
again cannot answer twice; a client retry, by contrast, would plan (and move) twice.
"""

from __future__ import annotations

import time
from typing import Callable
import warnings

from rclpy.utilities import get_rmw_implementation_identifier

#: Longest a server tries to answer a client whose response reader it has not matched [s].
ANSWER_DEADLINE = 2.0
#: Middleware whose servers drop an answer to a reader not matched yet.
DROPPING_MIDDLEWARE = ('rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def resend_dropped_answers(service, logger, on_lost: Callable[[], None]) -> None:
    """Make ``service`` send each answer again while Fast DDS drops it (up to the deadline).

    The executor answers through ``service.send_response``; it is wrapped here, and left
    alone for any other middleware. ``on_lost()`` is called (and an ERROR logged) for an
    answer still dropped after ``ANSWER_DEADLINE``.
    """
    if get_rmw_implementation_identifier() not in DROPPING_MIDDLEWARE:
        return
    send = service.send_response
    service.send_response = lambda response, header: send_until_taken(
        send, response, header, logger, on_lost)


def send_until_taken(send, response, header, logger, on_lost) -> bool:
    """Call ``send(response, header)`` until it sends; False if the answer was lost."""
    deadline = time.monotonic() + ANSWER_DEADLINE
    tries = 0
    while True:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            send(response, header)
        dropped = False
        for warning in caught:
            if issubclass(warning.category, RuntimeWarning) and \
                    'failed to send response' in str(warning.message):
                dropped = True
            else:  # not ours to swallow
                warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                       warning.lineno)
        if not dropped:
            if tries:
                logger.warning(f'the answer reached its client only at try {tries + 1} (its '
                               'response reader was discovered late)')
            return True
        tries += 1
        if time.monotonic() >= deadline:
            on_lost()
            logger.error(f'an answer was lost: its client was not matched within '
                         f'{ANSWER_DEADLINE:g} s ({tries} tries)')
            return False
