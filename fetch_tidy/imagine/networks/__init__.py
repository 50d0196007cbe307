"""The networks of goal imagination (torch modules and the tensor conventions they share); no training code."""
