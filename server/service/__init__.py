"""The device server (Player's role): a World's devices over Zenoh, or to a client in this
process."""
