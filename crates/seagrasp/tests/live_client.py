#!/usr/bin/env python3
"""A Foxglove WebSocket client (crates/seagrasp/tests/live.rs): subscribes to every channel a
`seagrasp demo --live` server advertises and decodes every message, until the server closes.

    live_client.py PORT [TIMEOUT_S]  -> JSON on stdout:
        {"topics": {topic: {"encoding", "schema", "count", "bytes"}}, "messages", "seconds",
         "messages_per_s", "latency_ms": {"median", "p95", "max"}, "subprotocol"}

Written against the protocol as the `websockets` package (PyPI) speaks WebSocket and Google's
`protobuf` package decodes Foxglove's schemas (each advertised with its FileDescriptorSet), JSON
with Python's json; no code of seagrasp's or of the foxglove SDK. Latency: the wall time a
`/live/wall_clock` message arrives minus the wall time the server stamped into it.
"""

import asyncio
import base64
import json
import struct
import sys
import time


async def run(port, timeout_s):
    import websockets
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    uri = f"ws://127.0.0.1:{port}"
    deadline = time.time() + timeout_s
    while True:
        try:
            ws = await websockets.connect(uri, subprotocols=["foxglove.sdk.v1"], max_size=None)
            break
        except OSError:
            if time.time() > deadline:
                raise
            await asyncio.sleep(0.05)
    channels, decoders, topics, latencies = {}, {}, {}, []
    first = last = None
    count = 0
    pool = descriptor_pool.DescriptorPool()
    async with ws:
        try:
            while time.time() < deadline:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.time()))
                if isinstance(msg, str):
                    op = json.loads(msg)
                    if op["op"] == "advertise":
                        subs = []
                        for ch in op["channels"]:
                            cid = ch["id"]
                            channels[cid] = ch
                            topics.setdefault(ch["topic"], {"encoding": ch["encoding"],
                                                            "schema": ch["schemaName"],
                                                            "count": 0, "bytes": 0})
                            if ch["encoding"] == "protobuf":
                                fds = descriptor_pb2.FileDescriptorSet.FromString(
                                    base64.b64decode(ch["schema"]))
                                for f in fds.file:
                                    try:
                                        pool.Add(f)
                                    except TypeError:
                                        pass  # already added by another channel
                                desc = pool.FindMessageTypeByName(ch["schemaName"])
                                cls = message_factory.GetMessageClass(desc)
                                decoders[cid] = cls.FromString
                            elif ch["encoding"] == "json":
                                decoders[cid] = lambda b: json.loads(b.decode())
                            else:
                                raise SystemExit(f"{ch['topic']}: no decoder for {ch['encoding']}")
                            subs.append({"id": cid, "channelId": cid})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    continue
                # Binary: opcode 1 = message data: u32 subscription id, u64 log time, payload.
                if msg[0] != 1:
                    continue
                sub, _log_time = struct.unpack_from("<IQ", msg, 1)
                payload = msg[13:]
                ch = channels[sub]
                value = decoders[sub](payload)
                now = time.time()
                t = topics[ch["topic"]]
                t["count"] += 1
                t["bytes"] += len(payload)
                count += 1
                first = now if first is None else first
                last = now
                if ch["topic"] == "/live/wall_clock":
                    latencies.append(time.time_ns() - value["wall_unix_ns"])
        except (websockets.ConnectionClosed, asyncio.TimeoutError):
            pass
        subprotocol = ws.subprotocol
    latencies.sort()
    pick = lambda q: latencies[min(len(latencies) - 1, int(q * len(latencies)))] / 1e6 if latencies else None
    span = (last - first) if first is not None and last is not None else 0.0
    print(json.dumps({
        "topics": topics, "messages": count, "seconds": span,
        "messages_per_s": count / span if span > 0 else None,
        "latency_ms": {"median": pick(0.5), "p95": pick(0.95),
                       "max": latencies[-1] / 1e6 if latencies else None},
        "subprotocol": subprotocol,
    }))


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        raise SystemExit(__doc__)
    asyncio.run(run(int(sys.argv[1]), float(sys.argv[2]) if len(sys.argv) == 3 else 120.0))
