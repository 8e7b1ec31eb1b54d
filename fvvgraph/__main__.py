from fvvgraph.cli import run

# Guarded: a process spawned by multiprocessing imports this module again and must not run.
if __name__ == "__main__":
    run()
