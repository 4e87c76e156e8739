"""`sbmb bringup` on the bridge board through the real Nano firmware in simavr: the simulated bike (its
wiring, the simulated hand) behind the firmware's pins and its emulated MPU-9250, the phone on the
HC-05's pin."""

from sbmb.boards import board_path
from sbmb.bringup.rig import make_bringup
from sbmb.bringup.sequence import run_steps
from sbmb.params import load_params
from sbmb.sim.hand import SimulatedHand
from sbmb.sim.simavr_harness import coupled_bike
from sbmb.sim.wiring import Wiring

PARAMS = load_params()


def bring_up_bridge(harness, wiring, board, out=None, start=None, end="servo_centre"):
    sim, _, clock = coupled_bike(harness, PARAMS, lean_deg=0.0, wiring=wiring, hold_until_s=1e9)
    hand = SimulatedHand(PARAMS, yes=True, phone=harness.rc)
    hand.attach(sim, clock)

    def opened(bridge):
        clock.written = lambda: bridge.link.tx_bytes if bridge.link.connected else 0
        return bridge

    ctx = make_bringup(board, PARAMS, hand, hardware={"port": harness.port, "clock": clock}, opened=opened,
                       out_path=out, yes=True, say=lambda text: None)
    try:
        return run_steps(ctx, start=start, end=end)
    finally:
        ctx.close()


def test_the_bridge_board_finds_the_mounting_and_the_reversals_through_the_firmware(firmware, tmp_path):
    from sbmb.sim.simavr_harness import Harness

    wiring = Wiring(imu_alignment=("+x", "-y", "-z"), wheel_motor_reversed=True, drive_motor_reversed=True,
                    servo_reversed=True)
    out = str(tmp_path / "fixed.toml")
    harness = Harness(firmware["harness"], firmware["bridge"])
    try:
        report = bring_up_bridge(harness, wiring, board_path("bridge"), out=out, end="rc_link")
    finally:
        harness.close()
    fixes = dict((s["name"], s["fix"]) for s in report["steps"] if s["fix"])
    assert report["steps"][0]["finding"].startswith("the Nano reports WHO_AM_I 0x71: MPU-9250 at 0x68; "
                                                    "AK8963 ready")
    assert ([s["name"] for s in report["steps"]][-2:] == ["servo_travel", "rc_link"]
            and report["steps"][-1]["passed"])
    assert fixes == {"mounting": {"imu": {"alignment": ["+x", "-y", "-z"]}},
                     "wheel_motor": {"wheel_motor": {"reverse": True}},
                     "drive_motor": {"drive_motor": {"reverse": True}},
                     "servo_direction": {"steer_servo": {"reverse": True}}}, report["steps"]
    harness = Harness(firmware["harness"], firmware["bridge"])
    try:
        again = bring_up_bridge(harness, wiring, out, start="mounting", end="servo_direction")
        phone = bring_up_bridge(harness, wiring, out, start="rc_link", end="rc_link")
        armed = bring_up_bridge(harness, wiring, out, start="first_arm", end="first_arm")
    finally:
        harness.close()
    assert armed["passed"], armed["steps"]
    assert "of the +-128 allowed" in armed["steps"][0]["finding"]
    assert again["passed"], [s for s in again["steps"] if not s["passed"]]
    assert phone["passed"] and phone["steps"][0]["finding"].startswith("1 byte from the phone")
