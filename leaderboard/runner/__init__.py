"""Running agents on episodes.

============  ===========================================================================
``evaluate``  ``crazyland eval``: an agent on seeded episodes of one task, with a summary
``episodes``  protocol episodes of the leaderboard, cut into independent chunks
``backends``  where chunks run: this process, local processes, batched worlds, Ray
============  ===========================================================================
"""
