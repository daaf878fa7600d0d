# Procedural anatomy (issue 3): the project's own code that generates anatomy meshes.
# (being written)
