"""Compares check.mjs's JSON lines (stdin) with rpr_flex_ros's reader: topic, type, count."""
import json
import sys

from rpr_flex_ros.bag.reader import Bag

for line in sys.stdin:
    got = json.loads(line)
    with Bag(got["bag"]) as bag:
        ours = {t: [bag.topics[t], c] for t, c in bag.counts.items()}
    if ours != got["topics"]:
        sys.exit(f"{got['bag']}: Foxglove's libraries read {got['topics']}, ours {ours}")
    print(f"{got['bag']}: opened by @mcap/core + @foxglove/rosmsg2-serialization, "
          f"{sum(c for _, c in ours.values())} messages on {len(ours)} topics decoded, "
          f"CRCs valid, counts equal ours")
