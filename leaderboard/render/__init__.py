"""The leaderboard's generated pages: ``pages`` (README.md and index.html) and ``svg`` (the
inline SVG plots).
"""
