"""The vehicle live in Foxglove (``--live [HOST:]PORT``): server.py serves the run log's
channels, parameters (params.py) and services over a Foxglove WebSocket (foxglove-sdk)."""
