"""post layer"""
