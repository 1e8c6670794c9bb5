package coman.tools;

import java.io.BufferedReader;
import java.io.ByteArrayInputStream;
import java.io.DataInput;
import java.io.DataInputStream;
import java.io.InputStreamReader;
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.nio.charset.StandardCharsets;
import java.util.Map;
import java.util.TreeMap;

import lcm.spy.LCMTypeDatabase;
import lcm.util.ClassDiscoverer;

/**
 * Headless check of what lcm-spy sees (used by `coman spy --check`).
 *
 * Run with the same CLASSPATH environment lcm-spy gets (lcm.jar + coman_msgs.jar).
 * 1. Lists every LCM type lcm.util.ClassDiscoverer finds on that class path (the discovery
 *    lcm-spy's type database does), one JSON line each: {"kind":"type","class":...,
 *    "fingerprint":"<16 hex digits>"}.
 * 2. Reads hex-encoded LCM messages from stdin, one per line; looks each up by its
 *    fingerprint in lcm.spy.LCMTypeDatabase and decodes it through the class's
 *    (DataInput) constructor, as lcm-spy does; prints {"kind":"decoded","index":i,
 *    "class":...,"remaining":<bytes left over>,"fields":{...}} (floating-point values as
 *    exact hexadecimal strings, Double.toHexString) or {"kind":"error","index":i,"error":...}.
 * Ends with {"kind":"done"}.
 */
public final class LcmSpyCheck {
    private LcmSpyCheck() {}

    public static void main(String[] args) throws Exception {
        final Map<String, Long> found = new TreeMap<>();
        ClassDiscoverer.findClasses(new ClassDiscoverer.ClassVisitor() {
            public void classFound(String jar, Class cls) {
                try {
                    Field f = cls.getField("LCM_FINGERPRINT");
                    if (Modifier.isStatic(f.getModifiers())) {
                        found.put(cls.getName(), f.getLong(null));
                    }
                } catch (NoSuchFieldException ex) {
                    // not an LCM type
                } catch (Throwable ex) {
                    // unloadable class: lcm-spy skips it too
                }
            }
        });
        StringBuilder sb = new StringBuilder();
        for (Map.Entry<String, Long> e : found.entrySet()) {
            sb.setLength(0);
            sb.append("{\"kind\":\"type\",\"class\":");
            quote(sb, e.getKey());
            sb.append(",\"fingerprint\":\"").append(hex(e.getValue())).append("\"}");
            System.out.println(sb);
        }
        System.out.flush();

        LCMTypeDatabase db = new LCMTypeDatabase();
        BufferedReader in = new BufferedReader(new InputStreamReader(System.in, StandardCharsets.US_ASCII));
        String line;
        int index = 0;
        while ((line = in.readLine()) != null) {
            line = line.trim();
            if (line.isEmpty()) {
                continue;
            }
            sb.setLength(0);
            try {
                byte[] data = unhex(line);
                DataInputStream dis = new DataInputStream(new ByteArrayInputStream(data));
                long fingerprint = (data.length >= 8) ? dis.readLong() : -1;
                dis.reset();
                Class<?> cls = db.getClassByFingerprint(fingerprint);
                if (cls == null) {
                    throw new IllegalArgumentException("no type with fingerprint " + hex(fingerprint));
                }
                Object o = cls.getConstructor(DataInput.class).newInstance(dis);
                sb.append("{\"kind\":\"decoded\",\"index\":").append(index).append(",\"class\":");
                quote(sb, cls.getName());
                sb.append(",\"remaining\":").append(dis.available()).append(",\"fields\":");
                dump(sb, o);
                sb.append('}');
            } catch (Throwable ex) {
                Throwable cause = (ex.getCause() != null) ? ex.getCause() : ex;
                sb.setLength(0);
                sb.append("{\"kind\":\"error\",\"index\":").append(index).append(",\"error\":");
                quote(sb, cause.toString());
                sb.append('}');
            }
            System.out.println(sb);
            index++;
        }
        System.out.println("{\"kind\":\"done\"}");
        System.out.flush();
    }

    static String hex(long v) {
        String h = Long.toHexString(v);
        StringBuilder s = new StringBuilder();
        for (int i = h.length(); i < 16; i++) {
            s.append('0');
        }
        return s.append(h).toString();
    }

    static byte[] unhex(String s) {
        if (s.length() % 2 != 0) {
            throw new IllegalArgumentException("odd hex length");
        }
        byte[] b = new byte[s.length() / 2];
        for (int i = 0; i < b.length; i++) {
            b[i] = (byte) Integer.parseInt(s.substring(2 * i, 2 * i + 2), 16);
        }
        return b;
    }

    /** Public instance fields of an LCM object as a JSON object (arrays, nested types). */
    static void dump(StringBuilder sb, Object o) throws IllegalAccessException {
        sb.append('{');
        boolean first = true;
        for (Field f : o.getClass().getFields()) {
            if (Modifier.isStatic(f.getModifiers())) {
                continue;
            }
            if (!first) {
                sb.append(',');
            }
            first = false;
            quote(sb, f.getName());
            sb.append(':');
            value(sb, f.get(o));
        }
        sb.append('}');
    }

    static void value(StringBuilder sb, Object v) throws IllegalAccessException {
        if (v == null) {
            sb.append("null");
        } else if (v.getClass().isArray()) {
            sb.append('[');
            int n = Array.getLength(v);
            for (int i = 0; i < n; i++) {
                if (i > 0) {
                    sb.append(',');
                }
                value(sb, Array.get(v, i));
            }
            sb.append(']');
        } else if (v instanceof String) {
            quote(sb, (String) v);
        } else if (v instanceof Boolean) {
            sb.append(((Boolean) v) ? "true" : "false");
        } else if (v instanceof Double || v instanceof Float) {
            // Exact: hexadecimal floating point ("0x1.8p1", Python's float.fromhex), or
            // "NaN" / "Infinity" / "-Infinity" (JSON has neither).
            double d = ((Number) v).doubleValue();
            quote(sb, (Double.isNaN(d) || Double.isInfinite(d)) ? Double.toString(d) : Double.toHexString(d));
        } else if (v instanceof Number) {
            sb.append(((Number) v).longValue());
        } else {
            dump(sb, v);
        }
    }

    static void quote(StringBuilder sb, String s) {
        sb.append('"');
        for (int i = 0; i < s.length(); i++) {
            char c = s.charAt(i);
            if (c == '"' || c == '\\') {
                sb.append('\\').append(c);
            } else if (c < 0x20 || c > 0x7e) {
                sb.append(String.format("\\u%04x", (int) c));
            } else {
                sb.append(c);
            }
        }
        sb.append('"');
    }
}
