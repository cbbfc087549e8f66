#!/usr/bin/python3
"""Generates THIRD_PARTY.md: the libraries the server links and the npm packages the web
client bundles, their licenses, and what they mean for distributing Raystream under
BSD-3-Clause.

  tests/release/third_party.py --write    rewrite THIRD_PARTY.md
  tests/release/third_party.py --check    exit 1 (and show the difference) if it is stale
  option --binary PATH                    default build/bin/raystream (./setup.sh build)

Sources: the `build` group of docker/packages.txt (direct dependencies); `ldd` of the
binary -> `dpkg -S` -> Debian packages (everything loaded at run time), `readelf -d` for
which library pulls in which; each package's /usr/share/doc/<pkg>/copyright (DEP-5: the
License of `Files: *`, else the checked tables below); web/package-lock.json and
web/node_modules/*/package.json. Debian versions are left out on purpose: point releases
change them, not the licenses.
"""
import argparse, difflib, json, re, subprocess, sys
from collections import deque
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / 'THIRD_PARTY.md'
DOC = Path('/usr/share/doc')
TOOLS = {'build-essential', 'cmake', 'ninja-build', 'pkg-config', 'openimageio-tools'}
TEST_ONLY = {'libgtest-dev'}
# Code the build itself puts into web/dist (Vite's module preload polyfill and helper).
WEB_BUILD_HELPERS = ['vite']

# Where `Files: *` describes the source package's programs rather than the library this
# binary package ships: a Files pattern of the paragraph that does (the license is still
# read from the file). Keys here and in FALLBACK: the binary package, else its source.
PARAGRAPH = {
    'libuuid1': 'libuuid/*', 'libblkid1': 'libblkid/*', 'libmount1': 'libmount/*',
    'libkeyutils1': 'keyutils.*', 'libdw1': 'lib*', 'libelf1': 'lib*', 'libidn2-0': '*.c',
    'libmariadb3': 'libmariadb/*', 'codec2': 'src/*', 'openimageio': 'CMakeLists.txt',
    'openjpeg2': 'CMakeLists.txt',
}
# Copyright files that are not DEP-5 or have no `Files: *`, and two where the binaries'
# license differs from the source's: (license, a phrase of the text it was read from, and
# that file if not the copyright file). The phrase is checked on every run, so a changed
# file stops the generator instead of keeping a stale entry.
FALLBACK = {
    'cairo': ('LGPL-2.1 or MPL-1.1', 'the GNU Lesser\nGeneral Public License (LGPL) version 2.1 or the Mozilla Public\nLicense (MPL) version 1.1'),
    'cfitsio': ('CFITSIO', 'Permission to freely use, copy, modify, and distribute this software'),
    'fontconfig': ('X11', 'Permission to use, copy, modify, distribute, and sell this software'),
    'gcc-12': ('GPL-3+ with GCC-exception-3.1', 'GCC RUNTIME LIBRARY EXCEPTION'),
    'libquadmath0': ('LGPL-2.1+', 'libquadmath/math:'),
    'glibc': ('LGPL-2.1+', 'Most of the GNU C library is under the following copyright'),
    'gnutls28': ('LGPL-2.1+', 'The main library is licensed under GNU Lesser\nGeneral Public License (LGPL) version 2.1+'),
    'libgcrypt20': ('LGPL-2.1+', 'License (library): LGPLv2.1+'),
    'libtasn1-6': ('LGPL-2.1+', 'The LIBTASN1 library is free software'),
    'gstreamer1.0': ('LGPL-2+', 'Upstream-Name: GStreamer core 1.0'),
    'gst-plugins-base1.0': ('LGPL-2+', 'gst-libs/gst/audio/gstaudiocdsrc.c'),
    'krb5': ('BSD-2-Clause', 'Copyright (C) 1985-'),
    'libaec': ('BSD-2-Clause', 'Redistribution and use in source and binary forms'),
    'libdc1394': ('LGPL-2.1+', 'License for all source files except examples/affine.c'),
    'libdrm': ('MIT', 'Permission is hereby granted, free of charge'),
    'libjpeg-turbo': ('IJG and BSD-3-Clause and Zlib', 'License: BSD-BY-LC-NE'),
    'libraw1394': ('LGPL-2.1+', 'GNU Lesser General Public'),
    'libselinux': ('public-domain', 'This library (libselinux) is public domain software'),
    'libusb-1.0': ('LGPL-2.1+', 'License of the libusb library and most examples'),
    'libwebp': ('BSD-3-Clause', 'Neither the name of Google nor the names of its contributors'),
    'libx11': ('X11', 'Permission is hereby granted'),
    'libxau': ('X11', 'Permission to use, copy, modify, distribute, and sell this software'),
    'libxcb': ('MIT', 'Permission is hereby granted, free of charge'),
    'libxdmcp': ('X11', 'Permission to use, copy, modify, distribute, and sell this software'),
    'libxext': ('X11', 'Permission is hereby granted'),
    'libxfixes': ('X11', 'Permission is hereby granted'),
    'libxrender': ('X11', 'Permission to use, copy, modify, distribute, and sell this software'),
    'numactl': ('LGPL-2.1', 'libnuma is under the GNU Lesser General Public License, v2.1'),
    'orc': ('BSD-2-Clause', 'Redistribution and use in source and binary forms'),
    'pixman': ('MIT', 'Permission is hereby granted, free of charge'),
    'rtmpdump': ('LGPL-2.1+', 'License of the librtmp library'),
    # Debian builds FFmpeg with --enable-gpl; `Files: *` (LGPL-2.1+) is about the source.
    'ffmpeg': ('GPL-2+', 'so the resulting binaries are licensed under GPL v2+'),
    # Debian's file has libtool's GPL-2+ only; libltdl's own notice (in libltdl-dev, which
    # libgdal-dev pulls in) is LGPL-2+ with an exception for programs built with libtool.
    'libltdl7': ('LGPL-2+', 'GNU Libltdl is free software', '/usr/include/ltdl.h'),
}
# Debian's short names of permissive licenses (lower case). A license that is none of
# these and not (L)GPL/MPL/CDDL stops the generator: read it, then classify it here.
PERMISSIVE = set('''mit expat x11 mit-1 isc zlib bsl-1.0 apache apache-2.0 xerces-apache-2.0
bsd-2-clause bsd-2 bsd-3-clause bsd-3 bsd3 bsd-c3 bsd-3-clause-clear bsd-3-clause-google
bsd-3-clause-alike-creatis bsd-3-clause-cambridge bsd-4-clause bsd-variant bsd-modified
bsd-modified-1 ijg public-domain pd curl libpng ftl hdf4 hylafax qhull postgresql openldap-2.8
ogdi-las offisev nrl-2-clause tu-berlin-2.0 attribution imath openexr cfitsio cc0-1.0 fsfullr
janik-permissive iconv-pd mingw-pd old-glib-tests-permissive expat_or_publicdomain_or_dualexpatpd'''.split())
SPDX = {'expat': 'MIT', 'bsd-3-clause': 'BSD-3-Clause', 'bsd-2-clause': 'BSD-2-Clause',
        'bsd-2': 'BSD-2-Clause', 'zlib': 'Zlib', 'pd': 'public-domain', 'apache': 'Apache-2.0'}
# Debian's own names for BSD-3-Clause: renamed only if the file's text of that license has
# the three clauses and no advertising clause.
BSD3_NAMES = {'bsd-modified', 'bsd-modified-1', 'bsd3', 'bsd-c3', 'bsd-3-clause-google'}
BSD3_CLAUSES = ('Redistributions of source code must retain', 'Redistributions in binary form must reproduce',
                'endorse or promote products')
GROUPS = ['permissive', 'weak copyleft', 'strong copyleft']
CONDITIONS = {
    'LGPL': 'keep linking it dynamically (as built); let users replace or relink the library; ship its '
            'license text and notices; provide or offer its source.',
    'MPL': 'ship the license; make the source of the MPL-covered files available (file-level copyleft).',
    'CDDL': 'ship the license; make the source of the CDDL-covered files available (file-level copyleft).',
    'GPL': 'whoever distributes the linked binary or the docker image distributes a combined work under the '
           'GPL: ship the license and offer the complete corresponding source of the combination (Raystream\'s '
           'BSD-3 code may be distributed that way), with no further restrictions. Nothing for the source.',
    'GPL-2 only': 'the FSF holds GPL-2 without "or later" incompatible with Apache-2.0, which other libraries '
                  'in the same binary use (oneTBB, OpenSSL): check it before distributing binaries.',
}


def run(*cmd):
    return subprocess.run(cmd, capture_output=True, text=True).stdout


def alternatives(expr):
    return [a.strip() for a in re.split(r'\s+or\s+', expr, flags=re.I)]


def classify(expr):
    """Index into GROUPS: 'or' takes the most permissive choice, 'and' the most restrictive part."""
    def part(p):
        low = p.lower().strip()
        if re.match(r'a?gpl', low) and 'gcc-exception' in low:
            return 0  # the runtime library exception: no condition on compiled programs
        if re.match(r'(lgpl|mpl|cddl)', low):
            return 1
        if re.match(r'a?gpl', low):
            return 2
        if re.sub(r'\s+with\s.*', '', low) in PERMISSIVE:  # an exception only adds permissions
            return 0
        raise SystemExit(f'third_party.py: unclassified license {p!r}: add it to PERMISSIVE after reading it')
    return min(max(part(a) for a in re.split(r'\s+and\s+', alt, flags=re.I)) for alt in alternatives(expr))


def spdx(expr):
    words = re.split(r'(\s+(?:or|and)\s+)', expr, flags=re.I)
    return ''.join(w.upper() if w.strip().lower() in ('or', 'and') else SPDX.get(w.lower(), w) for w in words)


def families(expr):
    """The CONDITIONS keys of the alternative a redistributor would pick."""
    alt = min(alternatives(expr), key=classify)
    found = [f for f in ('LGPL', 'MPL', 'CDDL', 'GPL') if re.search(rf'(^|[^L]){f}', alt)]
    if 'GPL' in found and all(a == 'GPL-2' for a in alternatives(expr) if a.startswith('GPL')):
        found.append('GPL-2 only')
    return found


def dep5(text):
    """The paragraphs of a DEP-5 copyright file as {field: value} ([] if not DEP-5)."""
    if not re.search(r'^Format:.*copyright-format', text, re.M):
        return []
    paras = []
    for block in re.split(r'\n[ \t]*\n', text):
        fields, key = {}, None
        for line in block.splitlines():
            if line[:1] in (' ', '\t') and key:
                fields[key] += '\n' + line.strip()
            elif ':' in line and not line.startswith('#'):
                key, _, val = line.partition(':')
                key = key.strip().lower()
                fields[key] = val.strip()
        paras.append(fields)
    return paras


def bsd3(expr, paras):
    def one(m):
        name = m.group(0)
        bodies = [p['license'] for p in paras if p.get('license', '').split('\n')[0].strip() == name]
        text = re.sub(r'\s+', ' ', re.sub(r'\n[*.]?', ' ', ' '.join(bodies)))  # ' * ' and ' .' lines
        standard = all(c in text for c in BSD3_CLAUSES) and 'advertising' not in text
        return 'BSD-3-Clause' if name.lower() in BSD3_NAMES and standard else name
    return re.sub(r'[\w.+~-]+', one, expr)


class Debian:
    def __init__(self):
        self.info = {}  # package -> (source, summary, depends)

    def load(self, pkgs):
        new = sorted(set(pkgs) - set(self.info))
        fmt = '-f=${Package}\t${source:Package}\t${binary:Summary}\t${Depends}\n'
        for line in run('dpkg-query', '-W', fmt, *new).splitlines() if new else []:
            name, src, summary, deps = line.split('\t')
            self.info[name] = (src or name, summary, deps)
        self.info.update({p: (p, '', '') for p in new if p not in self.info})  # not installed

    def source(self, pkg):
        self.load([pkg])
        return self.info[pkg][0]

    def copyright(self, pkg, seen=()):
        """(package whose file it is, its text); follows Depends when a package has none."""
        if (DOC / pkg / 'copyright').is_file():
            return pkg, (DOC / pkg / 'copyright').read_text(errors='replace')
        self.load([pkg])
        for dep in re.split(r'\s*[,|]\s*', self.info.get(pkg, ('', '', ''))[2]):
            dep = re.sub(r'[:( ].*', '', dep)
            if dep and dep not in seen:
                try:
                    return self.copyright(dep, seen + (pkg,))
                except LookupError:
                    pass
        raise LookupError(f'third_party.py: no copyright file for {pkg} or its dependencies')

    def license(self, pkg):
        owner, text = self.copyright(pkg)
        key = next((k for k in (pkg, owner, self.source(owner)) if k in PARAGRAPH or k in FALLBACK), None)
        if key in FALLBACK:
            lic, phrase, *where = FALLBACK[key]
            where = Path(where[0]) if where else DOC / owner / 'copyright'
            if phrase not in where.read_text(errors='replace'):
                raise SystemExit(f'third_party.py: FALLBACK[{key!r}]: {phrase!r} is no longer in {where}: re-check it')
            return lic
        paras, want = dep5(text), PARAGRAPH.get(key, '*')
        for p in paras:
            if want in p.get('files', '').split() and p.get('license', '').strip():
                return bsd3(p['license'].strip().split('\n')[0], paras)
        raise SystemExit(f'third_party.py: {pkg}: no "Files: {want}" paragraph in {DOC / owner}/copyright; '
                         'read it and add an entry to FALLBACK or PARAGRAPH')


def linked(binary):
    """The Debian packages of the libraries the binary loads: (packages, {path: package},
    {path: [paths it needs]}, [paths the binary itself needs])."""
    out = subprocess.run(['ldd', str(binary)], capture_output=True, text=True, check=True).stdout
    soname = dict(re.findall(r'^\s*(\S+) => (/\S+)', out, re.M))
    paths = sorted(set(soname.values()))
    def names(p):  # usrmerge: dpkg knows a file by /usr/lib or by /lib, maybe via a symlink
        return [c for q in (p, str(Path(p).resolve())) for c in (q, q[4:] if q.startswith('/usr/') else '/usr' + q)]
    owner = {}
    for line in run('dpkg', '-S', *sorted({c for p in paths for c in names(p)})).splitlines():
        pkgs, _, path = line.partition(': ')
        if not pkgs.startswith('diversion'):
            owner[path] = pkgs.split(', ')[0].split(':')[0]
    pkg_of = {}
    for p in paths:
        found = [owner[c] for c in names(p) if c in owner]
        if not found:
            raise SystemExit(f'third_party.py: {p} belongs to no Debian package')
        pkg_of[p] = found[0]
    needed = {}
    for block in re.split(r'^File: ', run('readelf', '-d', '-W', str(binary), *paths), flags=re.M)[1:]:
        name, _, rest = block.partition('\n')
        needed[name.strip()] = [soname[so] for so in re.findall(r'\(NEEDED\).*\[(.+?)\]', rest) if so in soname]
    return sorted(set(pkg_of.values())), pkg_of, needed, needed.pop(str(binary))


def routes(pkg_of, needed, top, label):
    """Per package: the direct dependencies whose libraries pull it in, and one shortest chain."""
    def walk(starts):  # breadth first, ties in NEEDED order
        parent, queue = {s: None for s in starts}, deque(starts)
        while queue:
            lib = queue.popleft()
            for n in needed.get(lib, []):
                if n not in parent:
                    parent[n] = lib
                    queue.append(n)
        return parent
    through = {}
    for t in top:
        for lib in walk([t]):
            through.setdefault(pkg_of[lib], set()).add(label(pkg_of[t]))
    parent, first = walk(top), {}
    for lib in parent:
        first.setdefault(pkg_of[lib], lib)
    def chain(lib):
        out = []
        while lib:
            out[:0] = [] if out and out[0] == pkg_of[lib] else [pkg_of[lib]]
            lib = parent[lib]
        return ' → '.join(['raystream'] + out)
    itself = {pkg_of[t] for t in top if label(pkg_of[t]) == pkg_of[t]}
    return {p: ('raystream itself' if p in itself else ', '.join(sorted(through[p])), chain(lib))
            for p, lib in first.items()}


def build_group():
    lines = (ROOT / 'docker/packages.txt').read_text().splitlines()
    return [f[1] for f in (l.split('#')[0].split() for l in lines)
            if len(f) == 2 and f[0] == 'build' and f[1] not in TOOLS]


def web_packages():
    """(bundled: [(name, version, license, why)], devDependencies: [(name, version, license)])."""
    lock = json.loads((ROOT / 'web/package-lock.json').read_text())['packages']
    def entry(name, parent):  # npm's resolution: the nearest enclosing node_modules first
        while True:
            key = (parent + '/' if parent else '') + 'node_modules/' + name
            if key in lock or not parent:
                return key
            parent = parent.rpartition('/node_modules/')[0]
    why = {f'node_modules/{n}': 'runtime dependency' for n in lock['']['dependencies']}
    todo = sorted(why)
    while todo:  # what the runtime dependencies pull in can end up in the bundle too
        key = todo.pop()
        for dep in sorted(lock[key].get('dependencies', {})):
            if entry(dep, key) not in why:
                why[entry(dep, key)] = f'needed by {key.rpartition("node_modules/")[2]}'
                todo.append(entry(dep, key))
    why.update({f'node_modules/{n}': 'injected by the build (module preload polyfill)' for n in WEB_BUILD_HELPERS})
    rows = []
    for key in sorted(why):
        name, meta = key.rpartition('node_modules/')[2], lock[key]
        pj = ROOT / 'web' / key / 'package.json'
        if pj.is_file():  # the installed package must agree with the lock file
            got = json.loads(pj.read_text())
            if (got['version'], got.get('license')) != (meta['version'], meta.get('license')):
                raise SystemExit(f'third_party.py: web/{key} differs from package-lock.json: run npm ci in web/')
        rows.append((name, meta['version'], meta.get('license', 'UNKNOWN'), why[key]))
    dev = [(n, lock[f'node_modules/{n}']['version'], lock[f'node_modules/{n}'].get('license', 'UNKNOWN'))
           for n in sorted(lock['']['devDependencies'])]
    return rows, dev


def render(binary):
    deb = Debian()
    pkgs, pkg_of, needed, top = linked(binary)
    direct = build_group()
    deb.load(pkgs + direct)
    lic = {p: deb.license(p) for p in pkgs + direct}
    via, by_source = {deb.source(d): d for d in direct}, {}
    for p in pkgs:
        by_source.setdefault(deb.source(p), []).append(p)
    route = routes(pkg_of, needed, top, lambda p: via.get(deb.source(p), p))
    groups = {g: [p for p in pkgs if GROUPS[classify(lic[p])] == g] for g in GROUPS}
    web, dev = web_packages()
    ok = all(classify(lic[d]) == 0 for d in direct) and all(classify(w[2]) == 0 for w in web)
    L = ['# Third-party software', '',
         'Generated by `tests/release/third_party.py --write` from Debian and npm package metadata: do not edit '
         'by hand; regenerate after changing docker/packages.txt, web/package.json or what the server links. '
         '`tests/release/third_party.py --check` (ctest `release.third_party`) fails when this file is stale. '
         'Debian licenses are the `License:` of `Files: *` in `/usr/share/doc/<package>/copyright`, or a checked '
         'entry of the script\'s PARAGRAPH and FALLBACK tables.', '',
         '## Summary: distributing Raystream under BSD-3-Clause', '',
         '- Raystream itself is BSD-3-Clause (`LICENSE`). The repository contains no third-party code, so '
         '**distributing the source** carries no condition from any dependency.',
         '- Every direct dependency of the server and every npm package bundled into `web/dist` is permissive and '
         'compatible with BSD-3-Clause; `web/dist/THIRD_PARTY_NOTICES.txt` carries the bundled packages\' license '
         'texts.' if ok else '- **Not every direct dependency is permissive: see the tables below.**',
         f'- The server binary loads libraries from {len(pkgs)} Debian packages, most through OpenImageIO and VTK: '
         + ', '.join(f'{len(groups[g])} {g}' for g in GROUPS) + '.',
         '- **Distributing binaries** (`build/bin/raystream`, the docker image) brings conditions for whoever does '
         'it: the permissive licenses want their notices shipped (the image keeps each package\'s '
         '`/usr/share/doc/<package>/copyright`; do not strip it), the weak- and strong-copyleft libraries add the '
         'conditions listed with them below. The image also carries the build group\'s other packages (compilers, '
         'tools) as separate programs (aggregation), each under its own license.', '',
         '## Server: direct dependencies (`build` group of docker/packages.txt)', '',
         '| Debian package | what | license | BSD-3 compatible | its runtime packages |', '|---|---|---|---|---|']
    for d in direct:
        note = ' (tests only, not in the binary)' if d in TEST_ONLY else ''
        compat = 'yes' if classify(lic[d]) == 0 else 'with conditions (see below)'
        L.append(f'| {d} | {deb.info[d][1]}{note} | {spdx(lic[d])} | {compat} | '
                 f'{", ".join(by_source.get(deb.source(d), [])) or "- (headers only)"} |')
    L += ['', f'## Server: everything the binary loads (`ldd build/bin/raystream`: {len(pkgs)} packages)', '']
    intro = {'permissive': 'Compatible with BSD-3-Clause; binary redistributions reproduce their notices.',
             'weak copyleft': 'Compatible with distributing Raystream under BSD-3-Clause, source and binaries; '
                              'binary redistributions meet these conditions:',
             'strong copyleft': 'Compatible with distributing the Raystream *source* under BSD-3-Clause (none of '
                                'their code is in it); they condition the *binaries*:'}
    for g in GROUPS:
        L += [f'### {g.capitalize()} ({len(groups[g])})', '', intro[g]]
        if g == 'permissive':
            bsd4 = [p for p in groups[g] if 'bsd-4' in lic[p].lower()]
            L[-1] += f' BSD-4-Clause ({", ".join(bsd4)}) adds the advertising clause.' if bsd4 else ''
            L += ['', '| package | license |', '|---|---|'] + [f'| {p} | {spdx(lic[p])} |' for p in groups[g]]
        else:
            used = sorted({f for p in groups[g] for f in families(spdx(lic[p]))}, key=list(CONDITIONS).index)
            L += [''] + [f'- **{f}**: {CONDITIONS[f]}' for f in used] + [
                '', '| package | license | conditions | comes through | shortest chain |', '|---|---|---|---|---|']
            L += [f'| {p} | {spdx(lic[p])} | {", ".join(families(spdx(lic[p])))} | {route[p][0]} | {route[p][1]} |'
                  for p in groups[g]]
        L.append('')
    L += ['## Web client: npm packages bundled into web/dist', '',
          'From web/package-lock.json: the runtime `dependencies` of web/package.json, what they pull in, and '
          'the code the build adds. Their license texts are in `web/dist/THIRD_PARTY_NOTICES.txt`, written by '
          'web/build/notices_plugin.ts from the modules that are actually in the bundles.', '',
          '| package | version | license | in the bundle as | BSD-3 compatible |', '|---|---|---|---|---|']
    L += [f'| {n} | {v} | {l} | {w} | {"yes" if classify(l) == 0 else "no"} |' for n, v, l, w in web]
    L += ['', '## Web client: development tools (top-level devDependencies, not shipped)', '',
          '| package | version | license |', '|---|---|---|'] + [f'| {n} | {v} | {l} |' for n, v, l in dev]
    return '\n'.join(L) + '\n'


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument('--write', action='store_true', help='rewrite THIRD_PARTY.md')
    mode.add_argument('--check', action='store_true', help='exit 1 if THIRD_PARTY.md is stale')
    ap.add_argument('--binary', type=Path, default=ROOT / 'build/bin/raystream')
    args = ap.parse_args()
    if not args.binary.is_file():
        sys.exit(f'third_party.py: {args.binary} not found: build it with ./setup.sh build')
    try:
        text = render(args.binary)
    except LookupError as e:
        sys.exit(str(e))
    if args.write:
        OUT.write_text(text)
        print(f'wrote {OUT.relative_to(ROOT)}')
        return 0
    old = OUT.read_text() if OUT.is_file() else ''
    if old == text:
        print('THIRD_PARTY.md is up to date')
        return 0
    diff = list(difflib.unified_diff(old.splitlines(), text.splitlines(), 'THIRD_PARTY.md (committed)',
                                     'THIRD_PARTY.md (generated)', lineterm='', n=0))
    plus = sum(1 for d in diff if d.startswith('+') and not d.startswith('+++'))
    minus = sum(1 for d in diff if d.startswith('-') and not d.startswith('---'))
    print(f'THIRD_PARTY.md is stale ({minus} lines differ from the generated {plus}): '
          'run tests/release/third_party.py --write', file=sys.stderr)
    print('\n'.join(diff[:60]) + ('\n...' if len(diff) > 60 else ''), file=sys.stderr)
    return 1


if __name__ == '__main__':
    sys.exit(main())
