"""``python -m coarsen`` is the same as the ``coarsen`` command."""

from coarsen.cli import main

if __name__ == "__main__":
    main()
