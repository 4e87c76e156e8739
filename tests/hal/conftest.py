import os

import pytest
import serial


@pytest.fixture
def pty_port():
    """(master fd, pyserial port on the slave side) of a real pty at 9600 baud, non-blocking."""
    master, slave = os.openpty()
    port = serial.Serial(os.ttyname(slave), 9600, timeout=0)
    yield master, port
    port.close()
    os.close(master)
    os.close(slave)
