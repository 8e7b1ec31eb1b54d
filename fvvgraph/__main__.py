from fvvgraph.cli import run

run()
