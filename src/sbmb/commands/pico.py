"""`sbmb pico COMMAND`: the controller on a Raspberry Pi Pico under MicroPython (docs/pico.md).

Each sub-command's module is imported only when it runs (sbmb.commands.loader)."""

SUBCOMMAND_KEY = "_pico"
SUBCOMMANDS = {
    "bundle": ("sbmb.commands.pico_bundle", "make the folder a Pico needs: main.py, the runtime as .mpy, the "
                                           "bike configuration, gains and calibration"),
    "deploy": ("sbmb.commands.pico_deploy", "copy a bundle to a Pico with mpremote and reset it"),
    "console": ("sbmb.commands.pico_console", "show a Pico's log (its USB serial)"),
    "sim": ("sbmb.commands.pico_sim", "Pico-in-the-loop: the bundle on the emulated RP2040, coupled to the "
                                     "simulated bike"),
    "faults": ("sbmb.commands.pico_faults", "the fault campaign's Pico rows on the emulated RP2040: motors "
                                           "off at its pins within each deadline"),
}


def add_arguments(parser):
    pass


def run(args):
    return args._pico(args)
