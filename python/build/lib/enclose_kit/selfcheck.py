"""Check the kit's decoder against cases with known verdicts.

usage: python -m enclose_kit.selfcheck CASES.jsonl

Each line: {"type": "observation"|"command"|"state"|"manifest", "key_expr",
"hex", "run_key" (hex), "n_agents", "steps"}. Prints one line per case, {"accepted": bool,
"error": str | null}, in the same order.
"""

import json
import sys

from .wire import (
    Limits,
    WireError,
    decode_command,
    decode_manifest,
    decode_observation,
    decode_state,
)

DECODERS = {
    "observation": decode_observation,
    "command": decode_command,
    "state": decode_state,
}


def verdict(case: dict) -> dict:
    data = bytes.fromhex(case["hex"])
    try:
        if case["type"] == "manifest":
            decode_manifest(data)
        else:
            DECODERS[case["type"]](data, bytes.fromhex(case["run_key"]), case["key_expr"],
                                   Limits(case["n_agents"], case["steps"]))
    except WireError as e:
        return {"accepted": False, "error": str(e)}
    return {"accepted": True, "error": None}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    with open(argv[0]) as f:
        for line in f:
            if line.strip():
                print(json.dumps(verdict(json.loads(line))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
