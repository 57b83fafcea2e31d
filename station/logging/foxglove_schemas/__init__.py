"""Official Foxglove JSON schemas (foxglove/foxglove-sdk ``schemas/jsonschema/``, MIT, see
LICENSE here), vendored because no Python package ships them. Loaded by
:mod:`station.logging.schemas`."""
