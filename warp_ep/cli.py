"""The ``warp-ep`` command line."""
import click


@click.group()
def main():
    """Batched Equilibrium-Point simulator."""


if __name__ == "__main__":
    main()
