"""laser_lib: the library behind the LASER reproduction study.

Modules, each named for what it holds:
    envs      robosuite task family (Door/Wipe, transfer variants, OSC baselines), robot state
    seeding   the one seeding function used everywhere
    laser     the LASER encoder/decoder/latent-dynamics model and its ablations (paper Sec. IV)
    data      the (s, a, s') transition dataset format
    wrappers  the latent-action wrapper that lets any agent act in a learned LASER space
"""

__version__ = "0.1.0"
