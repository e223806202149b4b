"""The lowest layer: helpers with no physics (input errors, reading a text file)."""
