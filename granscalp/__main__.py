"""python -m granscalp."""

from .cli import main

main()
