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
from pathlib import Path

import pinocchio as pin

from planner.errors import PlannerError

STDERR_FD = 2
URDFDOM_ERROR = "Error:"  # console_bridge's prefix of an error message


def _first_reason(said: str) -> str | None:
    """The first sentence of urdfdom's first error message in ``said``, or None."""
    for line in said.splitlines():
        text = line.strip()
        if text.startswith(URDFDOM_ERROR):
            reason = text[len(URDFDOM_ERROR) :].strip()
            return reason.split(".  ")[0].rstrip(".") if reason else None
    return None


def free_flyer_model(urdf: Path) -> pin.Model:
    """Pinocchio's model of ``urdf`` with a free-flyer root joint.

    Raises
    ------
    PlannerError
        one line naming ``urdf`` and urdfdom's first reason (else Pinocchio's message)
        when the file is no valid URDF model
    """
    sys.stderr.flush()
    with tempfile.TemporaryFile() as captured:
        saved = os.dup(STDERR_FD)
        os.dup2(captured.fileno(), STDERR_FD)
        try:
            model, error = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer()), None
        except (RuntimeError, ValueError) as exc:
            model, error = None, exc
        finally:
            os.dup2(saved, STDERR_FD)
            os.close(saved)
        captured.seek(0)
        said = captured.read().decode(errors="replace")
    if error is None:
        sys.stderr.write(said)
        return model
    message = str(error).strip()
    reason = _first_reason(said) or (message.splitlines()[0] if message else type(error).__name__)
    raise PlannerError(f"{urdf}: cannot parse URDF: {reason}")
