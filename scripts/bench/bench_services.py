#!/usr/bin/python3
"""Benchmark of the rotation-conversion service /quat2zyx (src/cw1q4_node.py).

Part 5a  round trip through a persistent rospy.ServiceProxy: /quat2zyx of the
         real node vs a do-nothing rospy service started here (same srv type,
         returns a constant response), measured in alternating blocks in the
         same run; a non-persistent proxy (a new connection per call) for scale.
Part 5b  4 concurrent client processes, each with its own persistent proxy:
         total calls/s and latency percentiles, real node vs do-nothing server.

Each run starts its own ROS master on a free loopback port and stops every
process it started when it ends.

Usage:  python scripts/bench/bench_services.py [--quick]
Raw figures go to bench/bench_services.json.
"""
import json
import os
import shutil
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

SCRIPT = os.path.abspath(__file__)
NULL_NAME = "/quat2zyx_null"
REAL_NAME = "/quat2zyx"
QUAT = (0.1826, 0.3651, 0.5477, 0.7303)


# --------------------------------------------------------- child programs

def run_null_server():
    """The do-nothing anchor: same srv type, a constant response, nothing computed."""
    import rospy
    from std_msgs.msg import Float64
    from cw1.srv import quat2zyx, quat2zyxResponse
    rospy.init_node("quat2zyx_null_server")
    response = quat2zyxResponse(Float64(0.0), Float64(0.0), Float64(0.0))
    rospy.Service(NULL_NAME, quat2zyx, lambda _req: response)
    rospy.spin()


def make_proxy(name, persistent=True):
    import rospy
    from cw1.srv import quat2zyx
    rospy.wait_for_service(name, timeout=20.0)
    return rospy.ServiceProxy(name, quat2zyx, persistent=persistent)


def request():
    from geometry_msgs.msg import Quaternion
    from cw1.srv import quat2zyxRequest
    return quat2zyxRequest(Quaternion(*QUAT))


def run_client(name, go_file, duration, out):
    """One of the concurrent clients: after warming up it writes <out>.ready, waits for
    go_file (holding the common start time) and calls as fast as it can for `duration` s."""
    import rospy
    rospy.init_node("bench_client", anonymous=True, disable_signals=True)
    proxy = make_proxy(name)
    req = request()
    for _ in range(50):
        proxy.call(req)
    open(out + ".ready", "w").close()
    while not os.path.exists(go_file):
        time.sleep(0.005)
    with open(go_file) as fh:
        start_at = float(fh.read())
    while time.time() < start_at:
        time.sleep(0.0005)
    lat = []
    clock = time.perf_counter
    end = clock() + duration
    t = clock()
    while t < end:
        proxy.call(req)
        t2 = clock()
        lat.append(t2 - t)
        t = t2
    proxy.close()
    with open(out, "w") as fh:
        json.dump(lat, fh)


# ------------------------------------------------------------- the bench

def timed_calls(proxy, req, n):
    clock = time.perf_counter
    lat = [0.0] * n
    for i in range(n):
        t = clock()
        proxy.call(req)
        lat[i] = clock() - t
    return lat


def pin_threads(pid, cpus):
    """Set the CPU affinity of every thread of process pid (one of ours)."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            os.sched_setaffinity(int(tid), cpus)
        except ProcessLookupError:
            pass


#: Where the client and the servers run in Part 5a.  On this VM a wake-up on the
#: other vCPU costs tens of microseconds each way, so an unpinned round trip is
#: bimodal (it depends on where the scheduler put the server's connection thread);
#: pinned, each placement is steady.
PLACEMENTS = (("same core", {0}, {0}), ("different cores", {0}, {1}))


def part_single(master, node_pids, blocks, per_block, n_fresh):
    import rospy
    req = request()
    proxies = {REAL_NAME: make_proxy(REAL_NAME), NULL_NAME: make_proxy(NULL_NAME)}
    resp = proxies[REAL_NAME].call(req)
    print(f"/quat2zyx{QUAT} -> x={resp.x.data:.6f} y={resp.y.data:.6f} z={resp.z.data:.6f}")
    for p in proxies.values():
        timed_calls(p, req, 200)  # warm-up: the servers' connection threads exist now
    all_cpus = os.sched_getaffinity(0)
    usable = len(all_cpus) >= 2 and {0, 1} <= all_cpus
    placements = PLACEMENTS if usable else (("unpinned", all_cpus, all_cpus),)
    results = {}
    tab = bl.Table("Part 5a - one client, persistent rospy.ServiceProxy, round trip",
                   ["placement", "service", "calls", "median (ms)", "p99 (ms)", "calls/s",
                    "server CPU per call (us)", "median / do-nothing"],
                   note=f"{blocks} alternating blocks of {per_block} calls per service and "
                        f"placement; client and server threads pinned (sched_setaffinity) to "
                        f"the cores named.  Server CPU from /proc/<pid>/stat (10 ms ticks, a "
                        f"rough figure).  The non-persistent proxy ran unpinned.")
    try:
        for place, client_cpus, server_cpus in placements:
            os.sched_setaffinity(0, client_cpus)
            for pid in node_pids.values():
                pin_threads(pid, server_cpus)
            for p in proxies.values():
                timed_calls(p, req, 100)
            lat = {k: [] for k in proxies}
            wall = {k: 0.0 for k in proxies}
            cpu = {k: 0.0 for k in proxies}
            for b in range(blocks):
                order = list(proxies.items())
                for name, p in (order if b % 2 == 0 else order[::-1]):
                    c0 = bl.cpu_seconds(node_pids[name])
                    t0 = time.perf_counter()
                    lat[name] += timed_calls(p, req, per_block)
                    wall[name] += time.perf_counter() - t0
                    cpu[name] += bl.cpu_seconds(node_pids[name]) - c0
            n = blocks * per_block
            s_null, s_real = bl.summary(lat[NULL_NAME]), bl.summary(lat[REAL_NAME])
            results[place] = {"null": s_null, "real": s_real,
                              "ratio_median": s_real["median"] / s_null["median"],
                              "calls_per_s": {k: n / v for k, v in wall.items()},
                              "server_cpu_per_call_s": {k: cpu[k] / n for k in cpu}}
            tab.add(place, "do-nothing rospy service, same srv (anchor)", n,
                    bl.ms(s_null["median"], 3), bl.ms(s_null["p99"], 3),
                    f"{n / wall[NULL_NAME]:.0f}", f"{cpu[NULL_NAME] / n * 1e6:.0f}", "1.00x")
            tab.add(place, "/quat2zyx (cw1q4_node.py)", n, bl.ms(s_real["median"], 3),
                    bl.ms(s_real["p99"], 3), f"{n / wall[REAL_NAME]:.0f}",
                    f"{cpu[REAL_NAME] / n * 1e6:.0f}",
                    bl.ratio(s_real["median"], s_null["median"]))
    finally:
        os.sched_setaffinity(0, all_cpus)
        for pid in node_pids.values():
            pin_threads(pid, all_cpus)
    fresh = rospy.ServiceProxy(REAL_NAME, proxies[REAL_NAME].service_class)
    lat_fresh = timed_calls(fresh, req, n_fresh)
    for p in proxies.values():
        p.close()
    s_fresh = bl.summary(lat_fresh)
    first = results[placements[0][0]]
    tab.add("unpinned", "/quat2zyx, non-persistent proxy (new connection per call)", n_fresh,
            bl.ms(s_fresh["median"], 3), bl.ms(s_fresh["p99"], 3),
            f"{n_fresh / sum(lat_fresh):.0f}", "-",
            bl.ratio(s_fresh["median"], first["null"]["median"]))
    tab.print()
    return {"placements": results, "fresh": s_fresh,
            "response": [resp.x.data, resp.y.data, resp.z.data]}, tab


def part_concurrent(master, node_pids, n_clients, duration, tmp):
    results = {}
    for name in (NULL_NAME, REAL_NAME):
        go_file = os.path.join(tmp, f"go_{name.strip('/')}")
        outs, procs = [], []
        for k in range(n_clients):
            out = os.path.join(tmp, f"client_{name.strip('/')}_{k}.json")
            outs.append(out)
            procs.append(bl.spawn([bl.python_exe(), SCRIPT, "--client", name, "--go-file",
                                   go_file, "--duration", repr(duration), "--result", out],
                                  env=master.env, log=out + ".log"))
        master.wait_for(lambda: all(os.path.exists(o + ".ready") for o in outs)
                        or any(p.poll() is not None for p in procs),
                        f"{n_clients} clients of {name} to connect", timeout=60)
        start_at = time.time() + 0.2
        c0 = bl.cpu_seconds(node_pids[name])
        with open(go_file + ".tmp", "w") as fh:
            fh.write(repr(start_at))
        os.rename(go_file + ".tmp", go_file)
        for p in procs:
            p.wait(timeout=duration + 60)
            if p.returncode != 0:
                raise RuntimeError(f"a client of {name} failed, see {outs[procs.index(p)]}.log")
            bl.stop_process(p)
        cpu = bl.cpu_seconds(node_pids[name]) - c0
        lat = []
        for out in outs:
            with open(out) as fh:
                lat += json.load(fh)
        s = bl.summary(lat)
        s["calls_per_s"] = len(lat) / duration
        s["server_cpu_fraction"] = cpu / (duration + 0.2)
        results[name] = s
    tab = bl.Table(f"Part 5b - {n_clients} concurrent client processes, {duration:g} s each",
                   ["service", "total calls/s", "median (ms)", "p99 (ms)",
                    "server CPU (% of a core)", "vs do-nothing calls/s"])
    sn, sr = results[NULL_NAME], results[REAL_NAME]
    tab.add("do-nothing rospy service (anchor)", f"{sn['calls_per_s']:.0f}",
            bl.ms(sn["median"], 3), bl.ms(sn["p99"], 3), f"{100 * sn['server_cpu_fraction']:.0f}",
            "1.00x")
    tab.add("/quat2zyx (cw1q4_node.py)", f"{sr['calls_per_s']:.0f}", bl.ms(sr["median"], 3),
            bl.ms(sr["p99"], 3), f"{100 * sr['server_cpu_fraction']:.0f}",
            bl.ratio(sr["calls_per_s"], sn["calls_per_s"]))
    tab.print()
    return results, tab


def main(argv=None):
    p = bl.parser(__doc__.splitlines()[0])
    p.add_argument("--null-server", action="store_true", help=argparse_hidden())
    p.add_argument("--client", metavar="SERVICE", help=argparse_hidden())
    p.add_argument("--go-file", help=argparse_hidden())
    p.add_argument("--duration", type=float, help=argparse_hidden())
    p.add_argument("--result", help=argparse_hidden())
    args = p.parse_args(argv)
    if args.null_server:
        return run_null_server()
    if args.client:
        return run_client(args.client, args.go_file, args.duration, args.result)

    info = bl.print_machine()
    tmp = tempfile.mkdtemp(prefix="cw1_bench_services_")
    with bl.RosMaster() as master:
        master.activate()
        node = bl.spawn(bl.node_command("cw1q4_node.py"), env=master.env,
                        log=os.path.join(tmp, "cw1q4_node.log"))
        null = bl.spawn([bl.python_exe(), SCRIPT, "--null-server"], env=master.env,
                        log=os.path.join(tmp, "null_server.log"))
        master.wait_for(lambda: master.has_service(REAL_NAME) and master.has_service(NULL_NAME),
                        "the services /quat2zyx and /quat2zyx_null (logs in " + tmp + ")")
        import rospy
        rospy.init_node("cw1_bench_services", disable_signals=True)
        pids = {REAL_NAME: node.pid, NULL_NAME: null.pid}
        if args.quick:
            single, tab_a = part_single(master, pids, blocks=2, per_block=300, n_fresh=20)
            conc, tab_b = part_concurrent(master, pids, 4, 1.0, tmp)
        else:
            single, tab_a = part_single(master, pids, blocks=6, per_block=2500, n_fresh=300)
            conc, tab_b = part_concurrent(master, pids, 4, 4.0, tmp)
        rospy.signal_shutdown("benchmark done")
    shutil.rmtree(tmp, ignore_errors=True)      # logs are kept only after a failure
    bl.save_json("bench_services", {"machine": info, "quick": args.quick, "single": single,
                                    "concurrent": conc,
                                    "tables": [tab_a.as_dict(), tab_b.as_dict()]}, args.out_dir)


def argparse_hidden():
    import argparse
    return argparse.SUPPRESS


if __name__ == "__main__":
    main()
