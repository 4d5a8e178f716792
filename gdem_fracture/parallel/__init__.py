"""Scale-out: the same run on many processes through MPI domain decomposition (issue 16).

* :mod:`gdem_fracture.parallel.partition` -- METIS parts of the tets' face-adjacency graph and
  the halo each part needs (no MPI: also used to study partitions of meshes larger than the
  machine runs).
* :mod:`gdem_fracture.parallel.domain` -- one rank's piece of the scene: its own tets, the ghost
  tets across its cut faces, the exchange plan, and its system built by the serial code.
* :mod:`gdem_fracture.parallel.driver` -- the time loop of a rank: the serial integrator with the
  ghosts' displacements exchanged before every force evaluation, reductions of the ledger.

mpi4py, mpich and pymetis are an optional extra: ``pip install -e '.[mpi]'``.
"""
