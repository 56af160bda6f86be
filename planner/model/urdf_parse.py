"""Pinocchio's model of a URDF, with urdfdom's own complaints turned into one error line.

urdfdom (inside ``pin.buildModelFromUrdf``) writes its reasons for refusing a file,
several lines each ("Error: parent link [x] of joint [y] not found ... at line 262 in
model.cpp"), straight to file descriptor 2, and the exception Pinocchio raises says only
"does not contain a valid URDF model". The parse runs with descriptor 2 redirected to a
temporary file, so that the first reason becomes the ``PlannerError`` and nothing else
reaches the terminal; what urdfdom says about a file it accepts is passed on unchanged.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
from pathlib import Path

import pinocchio as pin

from planner.errors import PlannerError

STDERR_FD = 2
ROOT_BODY = 1  # the free-flyer joint's body in the model: the root link and what is fixed to it
URDFDOM_ERROR = "Error:"  # console_bridge's prefix of an error message


def _first_reason(said: str) -> str | None:
    """The first sentence of urdfdom's first error message in ``said``, or None."""
    for line in said.splitlines():
        text = line.strip()
        if text.startswith(URDFDOM_ERROR):
            reason = text[len(URDFDOM_ERROR) :].strip()
            return reason.split(".  ")[0].rstrip(".") if reason else None
    return None


def _parse(urdf: Path) -> tuple[pin.Model | None, Exception | None, str]:
    """(model or None, the parse's exception or None, what urdfdom wrote on descriptor 2).

    Descriptor 2 belongs to the process: it is redirected only in the main thread (a dask
    worker thread's redirection could interleave with another's and leave it redirected);
    elsewhere urdfdom's lines go to stderr as they are.
    """
    if threading.current_thread() is not threading.main_thread():
        try:
            return pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer()), None, ""
        except (RuntimeError, ValueError) as exc:
            return None, exc, ""
    sys.stderr.flush()
    with tempfile.TemporaryFile() as captured:
        saved = os.dup(STDERR_FD)
        try:  # the redirection inside: a signal right after it still restores descriptor 2
            os.dup2(captured.fileno(), STDERR_FD)
            model, error = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer()), None
        except (RuntimeError, ValueError) as exc:
            model, error = None, exc
        finally:
            os.dup2(saved, STDERR_FD)
            os.close(saved)
        captured.seek(0)
        return model, error, captured.read().decode(errors="replace")


def free_flyer_model(urdf: Path) -> pin.Model:
    """Pinocchio's model of ``urdf`` with a free-flyer root joint.

    Raises
    ------
    PlannerError
        one line naming ``urdf`` and urdfdom's first reason (else Pinocchio's message)
        when the file is no valid URDF model; or when the base (the root link and the
        links fixed to it) has no mass
    """
    model, error, said = _parse(urdf)
    if error is None:
        if said:
            sys.stderr.write(said)
        if not model.inertias[ROOT_BODY].mass > 0:  # Pinocchio takes it as a massless base
            raise PlannerError(
                f"{urdf}: the root link and the links fixed to it have no <inertial>; expected the base "
                "body's mass and inertia"
            )
        return model
    message = str(error).strip()
    reason = _first_reason(said) or (message.splitlines()[0] if message else type(error).__name__)
    raise PlannerError(f"{urdf}: cannot parse URDF: {reason}")
