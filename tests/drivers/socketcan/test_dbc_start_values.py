"""A DBC that gives a named-value signal a start value (GenSigStartValue) must still load and
encode: cantools returns such a start value as a name, which once crashed the driver's encoder."""

from __future__ import annotations

from drivers.socketcan.codec import FrameEncoder
from drivers.socketcan.dbc import initial_value, load_dbc
from station.paths import config_dir


def test_start_value_of_a_named_signal_is_a_number(tmp_path):
    text = (config_dir() / "can" / "rov.dbc").read_text()
    extra = ('BA_DEF_ SG_ "GenSigStartValue" INT 0 65535;\nBA_DEF_DEF_ "GenSigStartValue" 0;\n'
             'BA_ "GenSigStartValue" SG_ 288 Request 1;\n')
    text = text.replace('BA_DEF_ BO_ "GenMsgCycleTime"', extra + 'BA_DEF_ BO_ "GenMsgCycleTime"', 1)
    path = tmp_path / "with_start.dbc"
    path.write_text(text)
    db = load_dbc(path)
    request = db.get_message_by_name("ARM_REQUEST").get_signal_by_name("Request")
    assert request.raw_initial == 1  # the file really gives a start value
    assert initial_value(request) == 1.0
    depth = db.get_message_by_name("DEPTH").get_signal_by_name("Depth")
    assert initial_value(depth) == 0.0
    # the encoder fills unset signals with their start values: ARM_REQUEST defaults to ARM here
    frame = FrameEncoder(db.get_message_by_name("ARM_REQUEST"), "Counter").encode({"Token": 3})
    decoded = db.decode_message(frame.arbitration_id, frame.data, decode_choices=False)
    assert decoded["Request"] == 1 and decoded["Token"] == 3
