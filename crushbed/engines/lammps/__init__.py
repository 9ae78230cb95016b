"""The LAMMPS engine (`--engine lammps`): the scene run by LAMMPS's granular package, also
under `mpirun` for beds beyond one machine. engine.py holds the mapping of the scene onto
LAMMPS (its docstring says every choice), motion.py BALL's law of motion inside LAMMPS's
steps."""

from crushbed.engines.lammps.engine import INSTALL, OPTIONS, LammpsEngine, _lammps

__all__ = ["INSTALL", "OPTIONS", "LammpsEngine", "_lammps"]
