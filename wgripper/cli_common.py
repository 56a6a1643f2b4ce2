"""What every ``wgripper`` subcommand shares: the help formatter and the ``--device`` option."""

from __future__ import annotations

import argparse
from typing import Callable

DEVICE_HELP = "device to simulate (Warp) and train (torch) on: cpu, cuda or cuda:N"
GRIPPER_HELP = ("the gripper the fingers are for: generic (the protocol's: 100 mm opening, 15 N), franka-hand "
                "(80 mm, 70 N) or robotiq-2f85 (55 mm between our fingers, 20 N). It sets the trials' grip "
                "force and the opening every object pose must fit, and the export mount. The simulated and "
                "exported finger is the protocol's 20 x 40 x 60 mm on every gripper: larger than the vendor's "
                "own (Franka ~21 x 26 x 54 mm, a 2F-85 pad 20 x 5 x 35 mm), and on the 2F-85 it stands 15 mm "
                "in front of the stock pad, hence 55 of its 85 mm (docs/export.md)")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` that shows each option's default exactly once.

    argparse's own formatter appends "(default: ...)" to every option, even where the help already
    names the default, where the default is None (an option whose real default comes from a config file)
    and for on/off flags (``--no-mirror`` would read "(default: True)"). Here:
    - a help text that already says "(default" is left as written;
    - an on/off flag reads "(default: off)": the flag is not given unless asked for;
    - an option whose default is None must say its default itself (a test walks every subcommand);
    - required options and positional arguments have no default to show.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "(default" in text or "%(default)" in text or action.default is argparse.SUPPRESS:
            return text
        if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
            return f"{text} (default: off)"
        if action.required or not action.option_strings or action.default is None:
            return text
        return f"{text} (default: %(default)s)"


def add_device_argument(parser: argparse.ArgumentParser, default: str | None = "cpu", note: str = "") -> None:
    """``--device``: where the command simulates or trains (the CPU unless asked)."""
    help_text = DEVICE_HELP if default is not None else f"{DEVICE_HELP} (default: {note})"
    parser.add_argument("--device", default=default, help=help_text)


def stage_bars() -> Callable[[str, int, int], None]:
    """A progress_fn(stage, done, total) that shows one tqdm bar per stage on stderr (``validate.crosscheck``
    calls it with stages 'object geometry', counted in objects, and 'mujoco:flat', ..., in trials)."""
    import sys

    from tqdm import tqdm

    bars: dict = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            unit = "object" if stage == "object geometry" else "trial"
            bars[stage] = tqdm(total=total, desc=stage, unit=unit, dynamic_ncols=True, file=sys.stderr)
        bars[stage].update(done - bars[stage].n)
        if done >= total:
            bars[stage].close()

    return progress
