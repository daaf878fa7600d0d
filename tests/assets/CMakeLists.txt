# Tests of the procedural anatomy (being written).
