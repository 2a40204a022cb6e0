/*
 * query_docs: the documents and requests the core query tests share,
 * written with single quotes (see fixture.h). Expected numbers come from
 * the worked example of dson-spec §3.4.
 */
#ifndef DSOND_QUERY_DOCS_H
#define DSOND_QUERY_DOCS_H

#include <math.h>

#define R2   (sqrt(2.0) / 2.0)
#define DEG  (M_PI / 180.0)
#define HEAD "{'file_version':'0.6.0.0','asset_info':{'id':'/data/test/Fig.dsf'},"

/* dson-spec §3.4's worked example (rotation z is supplied by requests). */
#define FIG_PATH "/data/test/Fig.dsf"
#define FIG_DOC                                                                                    \
    HEAD "'node_library':["                                                                        \
         "{'id':'F','name':'Fig','type':'figure'},"                                                \
         "{'id':'A','name':'boneA','type':'bone','parent':'#F','rotation_order':'YZX',"            \
         " 'center_point':[{'id':'x','value':0},{'id':'y','value':100},{'id':'z','value':0}],"     \
         " 'general_scale':{'id':'general_scale','value':2}},"                                     \
         "{'id':'B','name':'boneB','type':'bone','parent':'#A',"                                   \
         " 'center_point':[{'id':'y','value':150}]}]}"

#define FIG_REQUEST "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':90}}"

/* A second file whose root bone hangs under Fig's bone A (path in another case). */
#define EXTRA_PATH "/data/test/Extra.dsf"
#define EXTRA_DOC                                                                                  \
    HEAD "'node_library':["                                                                        \
         "{'id':'X','type':'bone','parent':'/DATA/Test/fig.DSF#A',"                                \
         " 'center_point':[{'id':'y','value':120}]},"                                              \
         "{'id':'Y','type':'bone','parent':'#X','center_point':[{'id':'y','value':130}]}]}"

/* The world matrices of F, A and B in FIG_REQUEST's answer. */
static const double A_MATRIX[16] = {0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0, 0, 100, 0, 1};
static const double B_MATRIX[16] = {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, -100, 100, 0, 1};
static const double I_MATRIX[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

#endif
