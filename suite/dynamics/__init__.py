"""The forces and kinematics as pure functions (numpy, no MuJoCo).

=================  =========================================================================
``rotors``         rotor thrust and torque, the motor lag, the mixer
``drag``           the paper's Eq. 5 rotor-speed drag on the air-relative velocity
``wind``           the Gaussian-vortex wind field (Eq. 6-7) and steady wind
``ground_effect``  the rotor thrust gain near the floor
``rotations``      quaternions, rotation matrices and Euler angles
=================  =========================================================================
"""
