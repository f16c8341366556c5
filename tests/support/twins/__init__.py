"""Two algorithms whose records look alike and whose code does not: ``left`` spins every robot
counter-clockwise, ``right`` clockwise (for the test that each runs its own code)."""
