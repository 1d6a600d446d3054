"""World generators: the derived worlds and the maze and arena families."""
