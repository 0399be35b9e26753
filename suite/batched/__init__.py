"""Many worlds at once: ``batch`` steps ``mujoco.batch`` worlds with the plugin, ``vector``
flies the landing task on them, bit for bit as one world at a time.
"""
