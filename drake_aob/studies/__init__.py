"""Studies over many runs: test beds of heart motion, design searches and their Pareto fronts.

Above the design layer and the motion models, below the command line; the Drake-side studies
(:mod:`drake_aob.studies.drake_runs`) use the scenario layer.
"""
