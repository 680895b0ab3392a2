"""What the controller acts on, simulated: the plant and the effects a scene switches on.

``friction`` (the plate's force with or without friction on its guide, and
the plate-height plant), ``pneumatics`` (the air's mass balance through the
regulator's valve into the membrane's volume), ``step_response`` (a pressure
step through it, what ``step`` and ``design`` report) and ``effects`` (the one
registry of simulated effects, each with the stage it acts at: the replay,
the simulated regulator and the rig simulator all ask it).
"""
