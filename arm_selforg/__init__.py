"""arm_selforg: self-organized task switching of a simulated 2-joint arm (Koglin, Sandor, Gros)."""
__version__ = '0.1.0'
