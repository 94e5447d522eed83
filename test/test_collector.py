"""A node process hands its start-up's objects to no garbage collection: a full collection
walks every tracked object with the GIL held, and after start-up (rclpy, numpy, the nodes)
there are 37,000-65,000, a stall of 14-30 ms of every realtime loop in the process."""
import subprocess
import sys
import textwrap

NODE = textwrap.dedent('''
    import gc, os, signal
    from rclpy.node import Node
    from cover_planner.ros.node_main import run

    class Probe(Node):
        def __init__(self):
            super().__init__('collector_probe')
            self.create_timer(0.05, self.report)

        def report(self):
            print('frozen', gc.get_freeze_count(), 'walked', len(gc.get_objects()),
                  flush=True)
            os.kill(os.getpid(), signal.SIGINT)

    run(Probe)
''')


def test_a_full_collection_in_a_running_node_walks_few_of_its_objects():
    result = subprocess.run([sys.executable, '-c', NODE], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    _, frozen, _, walked = result.stdout.split()
    # the start-up's objects are frozen; a collection walks only those made since
    assert int(frozen) > 10_000
    assert int(walked) < int(frozen) // 10, result.stdout
