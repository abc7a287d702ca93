"""The help format of segswarm's command lines: each option's default shown.

:class:`HelpFormatter` is the ``formatter_class`` of the ``segswarm`` command
and its subcommands (:mod:`segswarm.cli`), and of the baselines' experiment
command line, so that every ``--help`` reads alike. It imports nothing of
segswarm, so any command line can use it.
"""

from __future__ import annotations

import argparse


class HelpFormatter(argparse.HelpFormatter):
    """Help that shows each option's default (none for flags and unset options)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "%(default)" in text
            or default is None
            or isinstance(default, bool)
            or default is argparse.SUPPRESS
            or not action.option_strings
        ):
            return text
        return text + " (default: %(default)s)"


__all__ = ["HelpFormatter"]
