"""Scenes beyond CrowdNav's crossings (a room with furniture, the paper's PedSim-like hall); registered on import."""
