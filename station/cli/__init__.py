"""The ``rov-station`` command line. One module per command group, registered in app.py."""
