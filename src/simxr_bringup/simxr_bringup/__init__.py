"""The simxr command line, graph launch descriptions and example configurations."""
