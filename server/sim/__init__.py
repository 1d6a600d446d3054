"""The simulation core (Stage's role): world files, the kinds of model, the scene, time.

Imports neither Zenoh nor msgpack: a World is stepped directly in a test or a benchmark."""
