"""``python -m warp_ep.infer SPEC.toml [--out DIR] [--resume] ...``; see ``command``."""

from .command import infer

if __name__ == "__main__":
    infer(prog_name="python -m warp_ep.infer")
