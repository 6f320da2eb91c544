"""The stages room: binds the stage table (``mdsph.stages``) to the config models and runners
of ``mdprops`` and ``sphsolver``, and drives studies over them. Above both, below ``cli``."""
