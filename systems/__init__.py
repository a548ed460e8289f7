"""LeafSystems of the air-hockey world and agents: one system per module."""
