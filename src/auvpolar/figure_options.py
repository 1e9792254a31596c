"""The figures' two options, --format and --figure-style, without matplotlib: the command line builds its
parsers from here (a plain install has no plot extra), figures.py and campaign/figures.py draw by them.

    parse_formats("png,pdf")     # ('png', 'pdf'); FigureOptionError naming --format and the allowed values
"""
import argparse

FORMATS = ("png", "svg", "pdf")
DEFAULT_FORMATS = ("png",)
PRINT_STYLE, SCREEN_STYLE = "paper", "screen"      # --figure-style paper: for print, not the paper law
STYLES = (PRINT_STYLE, SCREEN_STYLE)
DEFAULT_STYLE = SCREEN_STYLE


class FigureOptionError(ValueError):
    """A bad --format or --figure-style: `key` is the option, the message names the allowed values."""

    def __init__(self, key, message):
        super().__init__(f"{key}: {message}")
        self.key, self.detail = key, message


def parse_formats(text):
    """'png,svg,pdf' (a comma list, or a sequence of names) -> ('png', 'svg', 'pdf'), duplicates dropped."""
    items = [t.strip() for t in text.split(",")] if isinstance(text, str) else [str(t).strip() for t in text]
    bad = [t for t in items if t not in FORMATS]
    if bad or not items:
        raise FigureOptionError("--format", f"unknown format {(bad or [''])[0]!r} (allowed: {', '.join(FORMATS)}, "
                                f"or a comma list of them such as png,pdf)")
    return tuple(dict.fromkeys(items))


def format_option(text):
    """argparse's type= for --format: its errors print as `argument --format: ...`, exit 2, before any work."""
    try:
        return parse_formats(text)
    except FigureOptionError as exc:
        raise argparse.ArgumentTypeError(exc.detail) from None


def add_options(p):
    """--format and --figure-style, as simulate, sweep and campaign take them."""
    p.add_argument("--format", dest="formats", type=format_option, default=DEFAULT_FORMATS, metavar="LIST",
                   help=f"the figures' file formats, a comma list of {', '.join(FORMATS)} (default png)")
    p.add_argument("--figure-style", dest="figure_style", choices=STYLES, default=DEFAULT_STYLE,
                   help="paper: 3.5 in wide, 8 pt text, no titles (a two-column layout's column); screen: for a "
                        "monitor (default)")
