"""Write velg_protocol.h from the host's protocol.py, so firmware and host cannot drift.

Reads protocol.py by path (it needs only the standard library): no venv, no package install.
Usage: python3 gen_protocol_h.py PROTOCOL_PY > velg_protocol.h
"""

import importlib.util
import sys


def main(path: str) -> None:
    spec = importlib.util.spec_from_file_location("velg_protocol", path)
    assert spec is not None and spec.loader is not None, path
    p = importlib.util.module_from_spec(spec)
    sys.modules["velg_protocol"] = p  # dataclasses look the module up by name
    spec.loader.exec_module(p)
    out = [
        "/* Generated from src/vel_gripper_driver/vel_gripper_driver/protocol.py by",
        " * gen_protocol_h.py: do not edit. */",
        "#ifndef VELG_PROTOCOL_H",
        "#define VELG_PROTOCOL_H",
        f"#define VELG_MAX_LINE_BYTES {p.MAX_LINE_BYTES}",
        f"#define VELG_ADC_COUNTS {p.ADC_COUNTS}",
        f"#define VELG_FULL_SCALE_KPA {int(p.FULL_SCALE_KPA)}",
        f'#define VELG_FAMILY "{p.FIRMWARE_ID[0]}"',
        f'#define VELG_VERSION "{p.FIRMWARE_ID[1]}"',
        f"#define VELG_HW_CAP_COUNTS {p.kpa_to_counts(p.DEVICE_MAX_PRESSURE_KPA)}",
        f"#define VELG_STEPS_PER_MM {int(p.DEVICE_STEPS_PER_MM)}",
        f"#define VELG_TRAVEL_STEPS {int(p.DEVICE_TRAVEL_MM * p.DEVICE_STEPS_PER_MM)}",
        f"#define VELG_DEVICE_WATCHDOG_MS {int(p.DEVICE_WATCHDOG_S * 1000)}",
    ]
    for name in ("FLAG_HOMED", "FLAG_MOVING", "FLAG_ENGAGED", "FLAG_STALLED", "FLAG_CAPPED"):
        out.append(f"#define VELG_{name} {getattr(p, name)}")
    for name in ("REG_LEAK", "REG_VALVE", "REG_SENSOR", "LOCK_STALL", "LOCK_STEPS", "LOCK_CLAMP"):
        out.append(f"#define VELG_{name} {getattr(p, name)}")
    for i, (name, spec_) in enumerate(p.COMMANDS.items()):
        out.append(f"#define VELG_CMD_{name} {i}")
        out.append(f"#define VELG_CMD_{name}_ARGS {spec_.args}")
    names = ", ".join(f'"{n}"' for n in p.COMMANDS)
    out.append(f"#define VELG_COMMAND_NAMES {{{names}}}")
    out.append(f"#define VELG_COMMAND_COUNT {len(p.COMMANDS)}")
    out.append("#endif")
    print("\n".join(out))


if __name__ == "__main__":
    main(sys.argv[1])
