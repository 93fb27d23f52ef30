function u = rand(varargin)
  % Replays a stored stream of uniform numbers in place of Octave's rand.
  %
  % run_channels.m puts this folder first on the path so that clean_channels'
  % random channel subsets come from the stream in the global RAND_REPLAY
  % (MATLAB's rand after rng('default'), computed in Python, see
  % make_fixtures.py) rather than from Octave's generator, whose
  % rng('default') state differs from MATLAB's. rand() returns the next
  % number; rand('state', s) (what rng('default') calls) restarts the stream;
  % rand('state') (rng's query) returns the position in it. RAND_NEXT counts
  % the numbers handed out. Anything else is an error, so that no other use of
  % rand goes unnoticed.
  global RAND_REPLAY RAND_NEXT
  if nargin == 0
    if RAND_NEXT > numel(RAND_REPLAY)
      error('rand shim: the stored stream of %d numbers is used up', numel(RAND_REPLAY));
    end
    u = RAND_REPLAY(RAND_NEXT);
    RAND_NEXT = RAND_NEXT + 1;
  elseif ischar(varargin{1}) && any(strcmp(varargin{1}, {'state', 'seed', 'twister'})) && nargin <= 2
    u = RAND_NEXT;
    if nargin == 2
      RAND_NEXT = 1;
    end
  else
    error('rand shim: only rand() and rand(''state''[, s]) are replayed');
  end
end
