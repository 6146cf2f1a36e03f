"""The `radiosity` command line: turns commands into library calls, holds no physics."""
