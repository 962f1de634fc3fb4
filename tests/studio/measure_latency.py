#!/usr/bin/env python3
"""Round-trip time of the studio's live requests (docs/studio.md): a refit with the chin pinned 30 px below
its model point, and a parameter update, each sent 20 times to a running `facecap studio`.
Usage: measure_latency.py URL FRAME   (e.g. http://127.0.0.1:8765/ 0)"""
import json
import re
import sys
import time
import urllib.request

url, frame = sys.argv[1].rstrip('/'), int(sys.argv[2])
# The per-run token the page embeds; every API call carries it.
token = re.search(r'name="facecap-token" content="([0-9a-f]+)"', urllib.request.urlopen(url + '/').read().decode()).group(1)


def get(path):
    return json.load(urllib.request.urlopen(urllib.request.Request(url + path, headers={'X-Facecap-Token': token})))


def post(path, body):
    req = urllib.request.Request(url + path, data=json.dumps(body).encode(),
                                 headers={'Content-Type': 'application/json', 'X-Facecap-Token': token})
    urllib.request.urlopen(req).read()


names = [p['name'] for p in get('/api/session')['points']]
f = get(f'/api/frame/{frame}')
targets = f['targets']
chin = names.index('chin')
targets[chin]['y'] += 30
targets[chin]['pinned'] = True
for what, path, body in (('fit', 'fit', {'targets': targets}), ('params', 'params', {'params': f['params']})):
    times = []
    for _ in range(20):
        t0 = time.perf_counter()
        post(f'/api/frame/{frame}/{path}', body)
        times.append(time.perf_counter() - t0)
    times.sort()
    print(f'{what}: median {1000 * times[10]:.1f} ms, max {1000 * times[-1]:.1f} ms over 20 requests')
post(f'/api/frame/{frame}/reset', {})
