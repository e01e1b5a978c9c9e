"""Mutation tests of the validated kernel (issue #22 item 3): see test_mutation_kernel.py."""
