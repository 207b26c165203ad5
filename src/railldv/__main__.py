"""``python -m railldv`` runs the command line."""

from railldv.cli import main

main()
