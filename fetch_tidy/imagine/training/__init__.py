"""Training of the goal-imagination networks: the shared trainer, one module per stage, the stage
table and the weights export.

Nothing that runs at inference imports this package (a layering test holds it).
"""
