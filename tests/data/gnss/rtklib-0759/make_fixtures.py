#!/usr/bin/env python3
"""Writes the RINEX 3 and RINEX 4 renderings of the 0759 files that the compression and RINEX 4
tests read. Run from this folder; standard library only. See README.md ("Derived fixtures").

- 07590920.05o -> 0759_3.04.rnx (not committed): RINEX 3.04, every epoch, the v2 codes
  L1 C1 L2 P2 renamed L1C C1C L2W C2W, each 16-column field copied as it is, the events
  (flag 4, "RINEX FILE SPLICE" comments) kept. That file is then
  compressed to CRINEX 3.0 with RNX2CRX (PyPI `hatanaka`), giving 07590920.05o.crx.
- 07590920.05n -> 07590920.rnx4n: RINEX 4.00 navigation, following the 4.00 record layout:
  one `> ION G01 LNAV` Klobuchar record from the ION ALPHA / ION BETA header lines (RINEX 2
  gives neither the transmitting satellite nor the time: G01 and the first record's Toc are
  used), then each ephemeris as `> EPH Gnn LNAV` and its 8 RINEX 3 lines, every 19-column
  number copied as it is (RINEX 2 puts them from column 4 with 3X, RINEX 3/4 with 4X).
"""

import sys


def label(line):
    return line[60:80].strip()


def obs_v3(src, dst):
    lines = open(src).read().splitlines()
    out = []
    i = 0
    header = {}
    while label(lines[i]) != "END OF HEADER":
        header[label(lines[i])] = lines[i]
        i += 1
    i += 1
    types = header["# / TYPES OF OBSERV"].split()[1:5]
    assert types == ["L1", "C1", "L2", "P2"], types
    out.append("     3.04           OBSERVATION DATA    G                   RINEX VERSION / TYPE")
    out.append("make_fixtures.py    estimator           20261224 000000 UTC PGM / RUN BY / DATE")
    for key in ["MARKER NAME", "APPROX POSITION XYZ", "ANTENNA: DELTA H/E/N"]:
        out.append(header[key])
    out.append("G    4 L1C C1C L2W C2W".ljust(60) + "SYS / # / OBS TYPES")
    out.append("    30.000".ljust(60) + "INTERVAL")
    out.append(header["TIME OF FIRST OBS"])
    out.append(" " * 60 + "END OF HEADER")
    while i < len(lines):
        head = lines[i]
        flag, n = int(head[28]), int(head[29:32])
        if 2 <= flag <= 5 and head[:26].strip() == "":
            # An event without a time: its header records follow, copied.
            out.append(">" + " " * 30 + f"{flag}{n:3d}")
            out += lines[i + 1 : i + 1 + n]
            i += 1 + n
            continue
        assert flag == 0 and head[68:80].strip() == "", head
        sats = []
        while len(sats) < n:
            line = lines[i]
            sats += [line[32 + 3 * k : 35 + 3 * k] for k in range(min(12, n - len(sats)))]
            i += 1
        yy, mo, dd, hh, mi = (int(head[3 * k : 3 * k + 3]) for k in range(5))
        out.append(f"> {2000 + yy:4d} {mo:02d} {dd:02d} {hh:02d} {mi:02d}{head[15:26]}  0{n:3d}")
        for s in sats:
            assert s[0] in " G", s
            out.append("G%02d" % int(s[1:]) + lines[i].rstrip())
            i += 1
    open(dst, "w").write("\n".join(out) + "\n")


def nav_v4(src, dst):
    lines = open(src).read().splitlines()
    i = 0
    header = {}
    while label(lines[i]) != "END OF HEADER":
        header[label(lines[i])] = lines[i]
        i += 1
    i += 1
    d19 = lambda line, k: line[3 + 19 * k : 22 + 19 * k]

    def d12(line, k):
        # ION ALPHA / BETA: 2X, 4D12.4 -> D19.12 text of the same number.
        text = line[2 + 12 * k : 14 + 12 * k].strip().replace("D", "E")
        return ("%.12E" % float(text)).replace("E", "D").rjust(19)

    records = []
    while i < len(lines):
        rec = lines[i : i + 8]
        i += 8
        first = rec[0]
        prn, yy, mo, dd, hh, mi = (int(first[0:2]),) + tuple(int(first[2 + 3 * k : 5 + 3 * k]) for k in range(5))
        sec = float(first[17:22])
        assert sec == int(sec), first
        sat = "G%02d" % prn
        epoch = f"{2000 + yy:4d} {mo:02d} {dd:02d} {hh:02d} {mi:02d} {int(sec):02d}"
        body = [f"{sat} {epoch}" + "".join(first[22 + 19 * k : 41 + 19 * k] for k in range(3))]
        for line in rec[1:]:
            n = (len(line.rstrip()) - 3 + 18) // 19
            body.append("    " + "".join(d19(line, k) for k in range(n)))
        records.append((sat, epoch, body))
    alpha, beta = header["ION ALPHA"], header["ION BETA"]
    a = [d12(alpha, k) for k in range(4)]
    b = [d12(beta, k) for k in range(4)]
    out = [
        "     4.00           N: GNSS NAV DATA    G: GPS              RINEX VERSION / TYPE",
        "make_fixtures.py    estimator           20261224 000000 UTC PGM / RUN BY / DATE",
        header["LEAP SECONDS"],
        " " * 60 + "END OF HEADER",
        "> ION G01 LNAV",
        "    " + records[0][1] + a[0] + a[1] + a[2],
        "    " + a[3] + b[0] + b[1] + b[2],
        "    " + b[3] + "0.000000000000D+00".rjust(19),
    ]
    for sat, _, body in records:
        out.append(f"> EPH {sat} LNAV")
        out += body
    open(dst, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    obs_v3("07590920.05o", sys.argv[1] if len(sys.argv) > 1 else "0759_3.04.rnx")
    nav_v4("07590920.05n", "07590920.rnx4n")
