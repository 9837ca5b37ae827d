"""The handctl serial bridge shared by the FSR band, SEM Glove and EMG bridges.

:mod:`.framing` (COBS frames, header, CRC: pure codec), :mod:`.codec` (the common message
set: HELLO, IDENTIFY, ACK...), :mod:`.link` (the host side of the port: acknowledged
commands, replug).
"""
