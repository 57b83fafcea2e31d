"""Manual flying with a gamepad (``--gamepad INDEX``): mapping files per pad model
(mapping.py, configs/gamepads/), input sources (input.py: pygame or recorded events), and
the pad itself (pilot.py: buttons -> requests, sticks -> the loop's ManualInput)."""
