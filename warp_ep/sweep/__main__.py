"""``python -m warp_ep.sweep SPEC --out DIR [--resume] [--workers N]``; see ``cli``."""

from .cli import main

if __name__ == "__main__":
    main(prog_name="python -m warp_ep.sweep")
