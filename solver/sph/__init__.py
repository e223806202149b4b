"""sph layer"""
