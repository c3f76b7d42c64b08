"""The lessons: one package per technique of the lecture, each registering its Scene class."""
