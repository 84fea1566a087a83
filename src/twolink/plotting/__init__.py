"""Plotting with matplotlib.

matplotlib is imported only inside these modules, never by ``import twolink``.
Every function takes the data to draw (a simulation result, a workspace) and
an optional ``ax``, returns the figure, and never calls ``plt.show()``.
"""
