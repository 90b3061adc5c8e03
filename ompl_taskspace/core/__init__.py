"""The shared core every layer builds on: parameters, exceptions, goals, dynamics, collision, worlds, problems.

Nothing here imports the rest of the package (spaces, robots, controllers, planners, problems,
setup, replay, benchmark or CLI); see ``docs/architecture.md``.
"""
