% mss_reference.m - reference trajectories of the MSS container ship (container.m, Son & Nomoto
% 1981) and Esso Osaka tanker (tanker.m, van Berlekom & Goddard 1972), computed with MSS itself
% (Fossen's Marine Systems Simulator, github.com/cybergalactic/MSS) in GNU Octave.
%
% Recipe (the CSV files beside this script were made so):
%   MSS=/path/to/MSS octave --no-gui --quiet tests/data/mss/mss_reference.m
% with MSS's own files unchanged: CRAFT/SHIP/models/container.m, CRAFT/SHIP/models/tanker.m and
% LIBRARY/numericalMethods/rk4.m (MSS's RK4 step).  The rudder servo and its limits, and the
% shaft dynamics, are MSS's (inside container.m and tanker.m).
%
% Manoeuvres, as coursekeeper runs them (tests/test_mss_ships.py): RK4 at h = 0.1 s from a
% straight course; a constant rudder order from t = 0 (turning circle), or the zig-zag rule of
% coursekeeper's ZigZagPilot decided at every step (first order to starboard, reversed when the
% heading deviation passes +-heading); two turns start with the shaft below its commanded speed
% (container 40 -> 70 rpm, tanker 50 -> 80 rpm) to exercise the shaft dynamics.  The package's rudder sign is "positive turns to
% starboard": the container's MSS sign is the same, the tanker's is the opposite (its
% N_delta < 0), so the tanker gets delta_c = -order.  Rows every 10 s.
1;

function write_case(name, ship, sgn, x0, nc, extra, T, order_fn, columns)
  h = 0.1;
  N = round(T / h);
  x = x0(:);
  out = [];
  s = 1;                       % zig-zag state: +1 starboard order, -1 port
  for i = 0:N
    t = i * h;
    [order, s] = order_fn(x, s);
    if mod(i, 100) == 0
      out = [out; t, x(:)'];
    end
    if i < N
      x = rk4(ship, h, x, [sgn * order, nc, extra]);
    end
  end
  f = fopen([name '.csv'], 'w');
  fprintf(f, '# MSS %s, commit %s, Octave %s; h = 0.1 s RK4 (MSS rk4.m)\n', ...
          func2str(ship), getenv('MSS_COMMIT'), version());
  fprintf(f, '%s\n', columns);
  for k = 1:rows(out)
    fprintf(f, '%.17g', out(k, 1));
    fprintf(f, ',%.17g', out(k, 2:end));
    fprintf(f, '\n');
  end
  fclose(f);
end

function [o, s] = constant(x, s, d)
  o = d;
end

function [o, s] = zigzag(x, s, d, hd, sgn, ipsi, ir)
  e = x(ipsi);                 % heading deviation from the initial heading 0 (rad)
  if s > 0 && e >= hd
    s = -1;
  elseif s < 0 && e <= -hd
    s = 1;
  end
  o = s * d;
end

mss = getenv('MSS');
addpath(fullfile(mss, 'CRAFT', 'SHIP', 'models'));
addpath(fullfile(mss, 'LIBRARY', 'numericalMethods'));
here = fileparts(mfilename('fullpath'));
cd(here);
d10 = 10 * pi / 180;

% container: x = [u v r x y psi p phi delta n], ui = [delta_c n_c]
cc = 't,u,v,r,x,y,psi,p,phi,delta,n';
x0c = [7 0 0 0 0 0 0 0 0 70];
cont = @(x, u) container(x, u(1:2));
write_case('container_turn10', cont, 1, x0c, 70, [], 600, ...
           @(x, s) constant(x, s, d10), cc);
write_case('container_zigzag10', cont, 1, x0c, 70, [], 600, ...
           @(x, s) zigzag(x, s, d10, d10, 1, 6, 3), cc);

% the shaft dynamics: the container from 40 rpm towards 70 rpm in a 10 deg turn
x0s = [7 0 0 0 0 0 0 0 0 40];
write_case('container_shaft40', cont, 1, x0s, 70, [], 300, ...
           @(x, s) constant(x, s, d10), cc);

% tanker: x = [u v r x y psi delta n], ui = [delta_c n_c h]
ct = 't,u,v,r,x,y,psi,delta,n';
x0t = [8.23 0 0 0 0 0 0 80];
write_case('tanker_turn10_deep', @tanker, -1, x0t, 80, 200, 1000, ...
           @(x, s) constant(x, s, d10), ct);
write_case('tanker_zigzag10_deep', @tanker, -1, x0t, 80, 200, 1200, ...
           @(x, s) zigzag(x, s, d10, d10, -1, 6, 3), ct);
write_case('tanker_turn10_shallow', @tanker, -1, x0t, 80, 25, 1000, ...
           @(x, s) constant(x, s, d10), ct);
% the shaft dynamics: the tanker from 50 rpm towards 80 rpm in a 10 deg turn
write_case('tanker_shaft50', @tanker, -1, [8.23 0 0 0 0 0 0 50], 80, 200, 300, ...
           @(x, s) constant(x, s, d10), ct);
